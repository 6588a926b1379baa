"""The study's cache: content-addressed entries keyed by the code, the volume and the scene.

Everything is cached by content under ``cache_dir`` (default ``OUT/.cache``): the reference
mesh under a hash of (code version, volume identity, iso, reference kind, ref_factor); the
reference frames under that plus the camera path and image size; a finished record (and its
pictures) under that plus the method and its parameters and the metrics. The *code version* is
a hash of the source of ``methods/``, ``metrics/`` and the parts of ``bench/`` that shape
results, so any code change recomputes. A volume's identity is the phantom's name and shape,
or the SHA-256 of the file's bytes.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np

from isobench.bench.imageio import atomic_path
from isobench.bench.study.scenes import MethodSpec, Scene

#: The source that shapes results, relative to the package root (the repository root in a source
#: tree, ``isobench/`` in an installed wheel): these folders, recursively, and these files.
_CODE_DIRS = ("methods", "metrics", "bench/study", "bench/volumes")
_CODE_FILES = ("bench/imageio.py",)
ROOT = Path(__file__).resolve().parents[2]


# -- identities and cache keys ------------------------------------------------------------

@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 (first 16 hex digits) of the package version and the source files that shape
    results: every ``.py`` under :data:`_CODE_DIRS` and :data:`_CODE_FILES`."""
    from importlib.metadata import PackageNotFoundError, version
    h = hashlib.sha256()
    try:
        h.update(version("isobench").encode())
    except PackageNotFoundError:
        h.update(b"unknown")
    files = sorted([*(p for d in _CODE_DIRS for p in (ROOT / d).rglob("*.py")),
                    *(ROOT / f for f in _CODE_FILES)])
    for p in files:
        if p.exists():
            h.update(str(p.relative_to(ROOT)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _digest(*parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()
                          ).hexdigest()[:24]


@functools.lru_cache(maxsize=64)
def _file_sha(path: str, mtime: float, size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def volume_identity(scene: Scene) -> str:
    """The phantom's name and shape, or the SHA-256 of the volume file (and spacing)."""
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES, data_root
    if scene.volume in PHANTOMS:
        shape = scene.shape or PHANTOMS[scene.volume].default_shape
        return f"phantom:{scene.volume}:{list(shape)}"
    if scene.volume in KNOWN_VOLUMES:
        path = data_root() / KNOWN_VOLUMES[scene.volume][0]
    else:
        path = Path(scene.volume)
    st = path.stat()
    return f"file:{_file_sha(str(path), st.st_mtime, st.st_size)}:{scene.spacing}"


def mesh_key(scene: Scene) -> str:
    return _digest("mesh", code_version(), volume_identity(scene), scene.iso, scene.reference,
                   scene.ref_factor)


def refframes_key(scene: Scene) -> str:
    return _digest("refframes", mesh_key(scene), scene.camera(), list(scene.size))


def record_key(scene: Scene, method: MethodSpec) -> str:
    return _digest("record", refframes_key(scene), scene.name, method.label, method.identity(),
                   scene.solver, scene.precision, scene.skip, list(scene.metrics),
                   scene.repeats)


class Cache:
    """Content-addressed files under ``root`` (None: nothing is cached; a temporary folder is
    used for the run's intermediate files)."""

    def __init__(self, root):
        self.enabled = root is not None
        self.root = Path(root) if root is not None else None

    def dir(self, kind: str, key: str) -> Path:
        return self.root / kind / key

    def mesh_path(self, scene) -> Path:
        return self.root / "reference" / f"{mesh_key(scene)}.npz"

    def refframes_dir(self, scene) -> Path:
        return self.dir("refframes", refframes_key(scene))

    def record_dir(self, scene, method) -> Path:
        return self.dir("records", record_key(scene, method))



def _save_npz(path: Path, **arrays) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

