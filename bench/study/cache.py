"""The study's cache: content-addressed entries keyed by the code, the volume and the scene.

Everything is cached by content under ``cache_dir`` (default ``OUT/.cache``): the reference
mesh under a hash of (code version, volume identity with its spacing, decimation and
prefilter, iso, reference kind, ref_factor: :func:`reference_key`, which ``isobench score``
shares, so a ``score --cache-dir OUT/.cache`` reuses the run's reference); the
reference frames under that plus the camera path and image size; a finished record (and its
pictures) under that plus the method and its parameters and the metrics. The *code version* is
a hash of the source of ``methods/``, ``metrics/`` and the parts of ``bench/`` that shape
results (:func:`code_files`), so any code change recomputes. The mesh row's record also keys on
the versions of the libraries that make its mesh and trace it (:data:`MESH_LIBRARIES`: a user's
mesh is scikit-image's, :mod:`bench.study.mesh_peers`). A volume's identity is the phantom's
name and shape, or the SHA-256 of the file's bytes.

*Verified entries.* Every entry the runner reads back (a record's ``record.json``, the reference
mesh ``.npz``, the reference frames' ``meta.json`` and ``frames.npz``) is written with a sidecar
``NAME.sha256`` holding the SHA-256 of its bytes, both under an exclusive ``fcntl.flock`` on
``NAME.lock`` (so two runs sharing a cache never interleave an entry and its checksum), each
file atomically (temporary name + rename). A read takes the shared lock, checks the checksum
and parses the payload; a missing sidecar, a checksum mismatch (a truncated or flipped file) or
a payload that does not parse removes the entry with one warning line on stderr, and the caller
recomputes it (:func:`read_entry`).
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np

from isobench.bench.imageio import atomic_path
from isobench.bench.study.scenes import MethodSpec, Scene

#: The source that shapes results, relative to the package root (the repository root in a source
#: tree, ``isobench/`` in an installed wheel): these folders, recursively, and these files.
_CODE_DIRS = ("methods", "metrics", "bench/study", "bench/volumes")
_CODE_FILES = ("bench/imageio.py",)
ROOT = Path(__file__).resolve().parents[2]
#: The distributions whose code makes the mesh row's result (``marching-cubes/embree@factor=F``):
#: part of its record key (:func:`record_key`).
MESH_LIBRARIES = ("scikit-image", "embreex")


# -- identities and cache keys ------------------------------------------------------------

def plugin_sources() -> list[Path]:
    """The source files of every installed plugin (the modules its entry points and specs name,
    :data:`methods.registry.PLUGIN_MODULES`; a package's every ``.py``), sorted."""
    import importlib.util

    from isobench.methods import registry
    registry.load_entry_points()
    files = set()
    for name in registry.PLUGIN_MODULES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.origin or not spec.has_location:
            continue
        origin = Path(spec.origin)
        files.update(origin.parent.rglob("*.py") if origin.name == "__init__.py" else [origin])
    return sorted(files)


def code_files() -> list[Path]:
    """The package's own source files that shape results, sorted: every ``.py`` under
    :data:`_CODE_DIRS` and the files of :data:`_CODE_FILES` that exist."""
    return sorted(p for p in [*(p for d in _CODE_DIRS for p in (ROOT / d).rglob("*.py")),
                              *(ROOT / f for f in _CODE_FILES)] if p.exists())


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 (first 16 hex digits) of the package version and the source files that shape
    results: :func:`code_files`, and the source of every installed plugin
    (:func:`plugin_sources`), so that editing a plugin recomputes."""
    from importlib.metadata import PackageNotFoundError, version
    h = hashlib.sha256()
    try:
        h.update(version("isobench").encode())
    except PackageNotFoundError:
        h.update(b"unknown")
    for p in code_files():
        h.update(str(p.relative_to(ROOT)).encode())
        h.update(p.read_bytes())
    for p in plugin_sources():
        h.update(p.name.encode())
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
    """The phantom's name and shape, or the SHA-256 of the volume file (and spacing, and the
    decimation and prefilter that make S of it)."""
    return volume_identity_of(scene.volume, scene.shape, scene.spacing, scene.decimate,
                              scene.prefilter, scene.invert)


def volume_identity_of(volume: str, shape=None, spacing=None, decimate: int = 1,
                       prefilter: str = "none", invert: bool = False) -> str:
    """:func:`volume_identity` of a volume source (a phantom or known name, or a file path)
    read with ``shape`` (phantoms), ``spacing`` (None: the file's), ``decimate``,
    ``prefilter`` and ``invert`` (the volume negated: ``--invert``, the scene key ``invert``)."""
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES, data_root
    tail = ":invert" if invert else ""
    if volume in PHANTOMS:
        shape = shape or PHANTOMS[volume].default_shape
        return f"phantom:{volume}:{[int(n) for n in shape]}{tail}"
    if volume in KNOWN_VOLUMES:
        path = data_root() / KNOWN_VOLUMES[volume].path
    else:
        path = Path(volume)
    st = path.stat()
    spacing = None if spacing is None else tuple(float(x) for x in spacing)
    return (f"file:{_file_sha(str(path), st.st_mtime, st.st_size)}:{spacing}"
            f":decimate={int(decimate)}:prefilter={prefilter}{tail}")


def reference_key(identity: str, iso: float, kind: str, ref_factor: int) -> str:
    """The reference mesh's cache key: the code, the volume's identity
    (:func:`volume_identity_of`), the isovalue, the reference kind and its refinement."""
    return _digest("mesh", code_version(), identity, float(iso), kind, int(ref_factor))


def mesh_key(scene: Scene) -> str:
    return reference_key(volume_identity(scene), scene.iso, scene.reference, scene.ref_factor)


def refframes_key(scene: Scene) -> str:
    return _digest("refframes", mesh_key(scene), scene.camera(), list(scene.size))


@functools.lru_cache(maxsize=1)
def mesh_library_versions() -> tuple[str, ...]:
    """``NAME==VERSION`` of each of :data:`MESH_LIBRARIES` (``NAME==unknown`` where not
    installed)."""
    from importlib.metadata import PackageNotFoundError, version
    out = []
    for name in MESH_LIBRARIES:
        try:
            out.append(f"{name}=={version(name)}")
        except PackageNotFoundError:
            out.append(f"{name}==unknown")
    return tuple(out)


def record_key(scene: Scene, method: MethodSpec) -> str:
    """A record's cache key: its reference frames' key, the method and the scene's options,
    and for the mesh row :func:`mesh_library_versions`."""
    libraries = list(mesh_library_versions()) if method.kind == "mesh" else []
    return _digest("record", refframes_key(scene), scene.name, method.label, method.identity(),
                   scene.solver, scene.precision, scene.skip, list(scene.metrics),
                   scene.repeats, *([libraries] if libraries else []))


class Cache:
    """Content-addressed files under ``root`` (None: nothing is cached; a temporary folder is
    used for the run's intermediate files)."""

    def __init__(self, root):
        self.enabled = root is not None
        self.root = Path(root) if root is not None else None

    def dir(self, kind: str, key: str) -> Path:
        return self.root / kind / key

    def mesh_path(self, scene) -> Path:
        return self.reference_path(mesh_key(scene))

    def reference_path(self, key: str) -> Path:
        """The reference mesh entry of :func:`reference_key` ``key``."""
        return self.root / "reference" / f"{key}.npz"

    def refframes_dir(self, scene) -> Path:
        return self.dir("refframes", refframes_key(scene))

    def record_dir(self, scene, method) -> Path:
        return self.dir("records", record_key(scene, method))



# -- verified entries ----------------------------------------------------------------------

def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


@contextlib.contextmanager
def entry_lock(path: Path, exclusive: bool):
    """``fcntl.flock`` on ``NAME.lock`` beside the entry: exclusive to write, shared to read."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def write_entry(path, data: bytes) -> None:
    """Write an entry and its checksum sidecar (module docstring)."""
    path = Path(path)
    with entry_lock(path, exclusive=True):
        with atomic_path(path) as tmp:
            tmp.write_bytes(data)
        with atomic_path(_sidecar(path)) as tmp:
            tmp.write_text(hashlib.sha256(data).hexdigest() + "\n")


def _discard(path: Path, why: str) -> None:
    print(f"isobench: warning: cache entry {path} is corrupt ({why}); recomputing it",
          file=sys.stderr)
    for p in (path, _sidecar(path)):
        p.unlink(missing_ok=True)


def read_entry(path, parse):
    """``parse(bytes)`` of a verified entry, or None when it is absent or bad (a bad one is
    removed with one warning line; the caller recomputes it)."""
    path = Path(path)
    if not path.exists():
        return None
    with entry_lock(path, exclusive=True):      # exclusive: a bad entry is removed under it
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return None
        try:
            want = _sidecar(path).read_text().strip()
        except (FileNotFoundError, UnicodeDecodeError):
            _discard(path, "no checksum")
            return None
        if hashlib.sha256(data).hexdigest() != want:
            _discard(path, "checksum mismatch")
            return None
        try:
            return parse(data)
        except Exception as exc:  # noqa: BLE001 - any parse failure means a bad entry
            _discard(path, f"{type(exc).__name__}: {exc}")
            return None


def write_json_entry(path, obj) -> None:
    write_entry(path, json.dumps(obj, indent=1, allow_nan=False).encode())


def read_json_entry(path):
    """The JSON object of a verified entry, or None (:func:`read_entry`)."""
    def parse(data):
        obj = json.loads(data)
        if not isinstance(obj, dict):
            raise ValueError("not a JSON object")
        return obj
    return read_entry(path, parse)


def read_npz_entry(path) -> dict | None:
    """The arrays of a verified ``.npz`` entry, or None (:func:`read_entry`)."""
    def parse(data):
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    return read_entry(path, parse)


def _save_npz(path: Path, **arrays) -> None:
    """Write arrays as a verified ``.npz`` entry."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_entry(Path(path), buf.getvalue())
