"""Volume sources: files, built-in phantoms and the known real volumes, as validated S grids.

``load_volume(source)`` turns a scene's volume source (DESIGN.md, "The house": a scene names its
volume) into a :class:`methods.volume.Volume` (arrays (z, y, x), spacing (dz, dy, dx)). Files are
read with their libraries, never with hand-written parsers:

========================  ============  ==========================================================
extension                 library       array order and spacing
========================  ============  ==========================================================
``.npy``                  numpy         as stored, taken as (z, y, x); spacing (1, 1, 1)
``.nrrd`` / ``.nhdr``     pynrrd        ``index_order='C'`` gives (z, y, x); spacing from the
                                        norms of 'space directions', else 'spacings', reversed
``.nii`` / ``.nii.gz``    nibabel       stored (x, y, z), transposed; header zooms reversed
``.mhd`` / ``.mha``       SimpleITK     ``GetArrayFromImage`` is (z, y, x); ``GetSpacing``
                                        (x, y, z) reversed
========================  ============  ==========================================================

Orientation (NRRD space directions' signs and rotation, NIfTI affines, ITK direction cosines) is
*not* applied: the voxel array is used in storage order, as LaMar, Hamann & Joy (1999, Section 4)
treat S as a rectilinear grid of point values; only the voxel sizes are taken from the header.

Known limitation: ITK's MetaIO (SimpleITK 2.5 / ITK 5.4) corrupts its heap on some malformed
MetaImage headers (e.g. ``NDims`` larger than the number of ``DimSize`` entries), which aborts
the process instead of raising; see Kitware/MetaIO issue #150. Such files cannot be caught here.

Known real volumes (DESIGN.md, "Data"), found under the data root: ``$ISOBENCH_DATA`` if set,
else the first existing of ``../shared/data`` relative to the current directory and relative to
the repository root (the parent of the ``bench`` package):

* ``headsq``: VTK's quarter-resolution CT-like head, 93 x 64 x 64 uint16, spacing
  (1.5, 3.2, 3.2) mm (dz, dy, dx) (``headsq/PROVENANCE.txt``); the closest public match to the
  paper's 64 x 64 x 68 CT skull (Section 7, Figs. 6-10).
* ``neghip``: the 66^3 uint8 negative-potential-of-a-high-potential-iron-protein simulation,
  spacing (1, 1, 1).
* ``cthead``: the CThead CT of a cadaver head (Stanford volume archive), 99 x 256 x 256 uint8,
  spacing (2, 1, 1) (``cthead/PROVENANCE.txt``): fine enough to be its own truth when decimated.

Every known volume carries a default isovalue and camera (:class:`KnownVolume`); a file gets the
oblique :data:`FILE_CAMERA`, never a view straight down an axis.

*Truth by decimation* (:func:`decimate_volume`): the methods see S = full[::D, ::D, ::D] (after
an optional antialiasing prefilter), spacing times D, and the reference is built from the full
data trimmed to ``(n - 1) D + 1`` samples per axis, so S's box is the full box and S index i is
full index D i in one world frame.
"""

from __future__ import annotations

import os
import re
import tokenize
import zlib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from isobench.bench.volumes.phantoms import PHANTOMS
from isobench.methods.errors import InputError
from isobench.methods.volume import Volume, make_volume

__all__ = ["FILE_CAMERA", "KNOWN_VOLUMES", "SUPPORTED_EXTENSIONS", "KnownVolume", "data_root",
           "decimate_volume", "default_camera", "default_iso", "list_sources", "load_volume",
           "parse_prefilter"]

class KnownVolume(NamedTuple):
    """A known real volume: ``path`` under the data root, ``spacing`` (dz, dy, dx), a
    ``description``, the default isovalue and camera (``rotate`` yaw, pitch, roll degrees and
    ``zoom``) that show its surface, and a ``surface`` naming what that isovalue shows."""

    path: str
    spacing: tuple[float, float, float]
    description: str
    default_iso: float
    rotate: tuple[float, float, float]
    zoom: float
    surface: str


#: Known real volumes by name (module docstring).
KNOWN_VOLUMES: dict[str, KnownVolume] = {
    "headsq": KnownVolume("headsq/headsq_quarter.npy", (1.5, 3.2, 3.2),
                          "VTK quarter-resolution CT-like head, 93 x 64 x 64 uint16",
                          1150.0, (30.0, 20.0, 0.0), 1.2, "bone"),
    "neghip": KnownVolume("neghip/neghip.npy", (1.0, 1.0, 1.0),
                          "negative potential of a high-potential iron protein, 66^3 uint8",
                          64.0, (30.0, 20.0, 0.0), 1.2, "potential lobes"),
    "cthead": KnownVolume("cthead/cthead.npy", (2.0, 1.0, 1.0),
                          "CThead CT of a cadaver head, 99 x 256 x 256 uint8",
                          110.0, (30.0, -60.0, 0.0), 1.3, "skull"),
}

#: The default camera of a volume file: oblique, so no face of S's box is seen head on.
FILE_CAMERA = ((30.0, 20.0, 0.0), 1.0)


def default_camera(source: str) -> tuple[tuple[float, float, float], float]:
    """``(rotate, zoom)`` that shows ``source``'s surface: the phantom's or known volume's own
    camera (the one its built-in scene and ``isobench run`` use), else :data:`FILE_CAMERA`."""
    if source in PHANTOMS:
        ph = PHANTOMS[source]
        return tuple(ph.default_rotate), float(ph.default_zoom)
    if source in KNOWN_VOLUMES:
        kv = KNOWN_VOLUMES[source]
        return tuple(kv.rotate), float(kv.zoom)
    return FILE_CAMERA


def default_iso(source: str) -> float | None:
    """The default isovalue of a phantom or known volume (None for a file)."""
    if source in PHANTOMS:
        return float(PHANTOMS[source].default_iso)
    if source in KNOWN_VOLUMES:
        return float(KNOWN_VOLUMES[source].default_iso)
    return None


#: Supported file name endings, lower case (``.nii.gz`` before ``.nii`` style matching).
SUPPORTED_EXTENSIONS = (".npy", ".nrrd", ".nhdr", ".nii", ".nii.gz", ".mhd", ".mha")

_REPO_ROOT = Path(__file__).resolve().parents[2]


def list_sources() -> list[str]:
    """Names ``load_volume`` accepts besides file paths: the phantoms, then the known volumes."""
    return list(PHANTOMS) + list(KNOWN_VOLUMES)


def data_root() -> Path:
    """The folder holding the known real volumes.

    ``$ISOBENCH_DATA`` if set (it must exist), else the first existing of ``./../shared/data``
    (relative to the current directory) and ``<repository root>/../shared/data`` (DESIGN.md, "Data":
    tests and CI reach the data as ``../shared/data``). Raises :class:`InputError` saying where it
    looked.
    """
    env = os.environ.get("ISOBENCH_DATA")
    if env:
        root = Path(env).expanduser()
        if root.is_dir():
            return root
        raise InputError(f"ISOBENCH_DATA: expected a data folder, but {str(root)!r} "
                         f"is not a directory")
    candidates = [Path.cwd() / ".." / "shared" / "data", _REPO_ROOT / ".." / "shared" / "data"]
    for c in candidates:
        if c.is_dir():
            return c.resolve()
    looked = ", ".join(repr(str(c.resolve())) for c in candidates)
    raise InputError(f"data root: no data folder found; looked in {looked} "
                     f"(set ISOBENCH_DATA to the folder holding headsq/ and neghip/)")


def _extension(path: Path) -> str | None:
    name = path.name.lower()
    for ext in sorted(SUPPORTED_EXTENSIONS, key=len, reverse=True):
        if name.endswith(ext):
            return ext
    return None


def _stem(path: Path, ext: str) -> str:
    return path.name[: len(path.name) - len(ext)] or path.name


def _reason(exc: BaseException) -> str:
    """A library's exception, in short: its type and its message on one line.

    SimpleITK prefixes its message with a line naming the C++ source file; that line and ITK's
    ``ITK ERROR: Class(0x...):`` / ``sitk::ERROR:`` prefixes are dropped.
    """
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    lines = [re.sub(r"^(sitk::ERROR:|ITK ERROR:(\s*\w+\(0x[0-9a-fA-F]+\):)?)\s*", "", ln)
             for ln in lines if not re.match(r"^Exception thrown in .*:\d+:$", ln)]
    msg = "; ".join(ln for ln in lines if ln)
    if len(msg) > 240:
        msg = msg[:237] + "..."
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _library_errors() -> tuple[type[BaseException], ...]:
    """The exception types the readers raise on corrupt, truncated or unreadable files.

    Found by the tests and by fuzzing the readers with mutated and truncated files: numpy raises
    ValueError (also for pickle refusals), EOFError and tokenize.TokenError (a garbled .npy
    header); pynrrd NRRDError, KeyError (unknown type), StopIteration (empty header), zlib.error;
    nibabel ImageFileError, HeaderDataError, OSError, OverflowError (mmap); SimpleITK
    RuntimeError. MemoryError: a corrupt header can claim an absurd size.
    """
    errs: list[type[BaseException]] = [ValueError, OSError, EOFError, RuntimeError, MemoryError,
                                        StopIteration, KeyError, OverflowError, zlib.error,
                                        tokenize.TokenError]
    try:
        import nrrd
        errs.append(nrrd.NRRDError)
    except ImportError:  # pragma: no cover - a dependency
        pass
    try:
        from nibabel.filebasedimages import ImageFileError
        from nibabel.spatialimages import HeaderDataError
        errs += [ImageFileError, HeaderDataError]
    except ImportError:  # pragma: no cover - a dependency
        pass
    return tuple(errs)


def _read_npy(path: Path):
    arr = np.load(path, allow_pickle=False)
    if not isinstance(arr, np.ndarray):     # an .npz archive under a .npy name
        close = getattr(arr, "close", None)
        if close is not None:
            close()
        raise ValueError("the file is an .npz archive, not a single .npy array")
    return arr, None


def _read_nrrd(path: Path):
    import nrrd

    data, header = nrrd.read(str(path), index_order="C")
    spacing = None
    if data.ndim == 3:
        dirs = header.get("space directions")
        if dirs is not None:
            d = np.asarray(dirs, dtype=np.float64)
            if d.ndim != 2 or d.shape[0] != 3 or not np.isfinite(d).all():
                raise InputError(f"{path}: expected three spatial 'space directions' "
                                 f"(one per axis), got {dirs!r}")
            spacing = tuple(np.linalg.norm(d, axis=1)[::-1])
        elif header.get("spacings") is not None:
            spacing = tuple(np.asarray(header["spacings"], dtype=np.float64)[::-1])
    return data, spacing


def _read_nifti(path: Path):
    import nibabel as nib
    from nibabel.openers import ImageOpener

    img = nib.load(str(path), mmap=False)     # no memory map: the Volume owns its values
    data = np.asarray(img.dataobj)
    while data.ndim > 3 and data.shape[-1] == 1:   # a 3-D volume stored with a unit time axis
        data = data[..., 0]
    spacing = None
    if data.ndim == 3:
        data = data.transpose(2, 1, 0)
        # nibabel silently repairs zero (-> 1) and negative (-> abs) pixdim on load; read the
        # header as stored so that a bad header spacing is reported, not guessed.
        with ImageOpener(str(path)) as fobj:
            raw = type(img.header).from_fileobj(fobj, check=False)
        zooms = np.asarray(raw["pixdim"][1:4], dtype=np.float32)
        # float32 in the header: take the shortest decimal that rounds to each
        spacing = tuple(float(str(z)) for z in zooms)[::-1]
    return data, spacing


#: MetaImage ``ElementType`` -> bytes per element (MetaIO's MET_ValueTypeSize).
_MET_BYTES = {"MET_CHAR": 1, "MET_UCHAR": 1, "MET_SHORT": 2, "MET_USHORT": 2, "MET_INT": 4,
              "MET_UINT": 4, "MET_LONG": 4, "MET_ULONG": 4, "MET_LONG_LONG": 8,
              "MET_ULONG_LONG": 8, "MET_FLOAT": 4, "MET_DOUBLE": 8}


def _check_mhd_data(path: Path) -> None:
    """A ``.mhd`` whose uncompressed data file is shorter than its header says: name the data
    file and by how many bytes it is short (SimpleITK only says "No such file or directory")."""
    try:
        fields = dict(line.split("=", 1) for line in path.read_text(errors="replace")
                      .splitlines() if "=" in line)
    except OSError:
        return
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    data_file = fields.get("ElementDataFile", "")
    if fields.get("CompressedData", "False").lower() == "true" or \
            data_file in ("", "LOCAL", "LIST") or "%" in data_file:
        return
    try:
        dims = [int(x) for x in fields["DimSize"].split()]
        size = _MET_BYTES[fields["ElementType"]] * int(fields.get("ElementNumberOfChannels", 1))
        header = int(fields.get("HeaderSize", 0))
    except (KeyError, ValueError):
        return                      # SimpleITK names what is wrong with the header
    raw = path.parent / data_file
    need = int(np.prod(dims)) * size + max(header, 0)
    if not raw.is_file():
        raise InputError(f"{path}: its data file {raw} (ElementDataFile) does not exist")
    have = raw.stat().st_size
    if have < need:
        raise InputError(f"{path}: its data file {raw} is short: {have} bytes, expected "
                         f"{need} (DimSize {' x '.join(map(str, dims))} of "
                         f"{fields['ElementType']}); {need - have} bytes missing")


def _read_itk(path: Path):
    import SimpleITK as sitk

    if path.suffix.lower() == ".mhd":
        _check_mhd_data(path)

    reader = sitk.ImageFileReader()
    reader.SetFileName(str(path))
    reader.ReadImageInformation()
    # The header's spacing as stored: ReadImage turns a negative spacing into a flipped
    # direction matrix, which isobench does not apply (see the module docstring).
    raw_spacing = reader.GetSpacing()
    img = reader.Execute()
    if img.GetNumberOfComponentsPerPixel() != 1:
        raise InputError(f"{path}: expected a scalar image, got "
                         f"{img.GetNumberOfComponentsPerPixel()} components per pixel")
    data = sitk.GetArrayFromImage(img)
    spacing = tuple(raw_spacing)[::-1] if img.GetDimension() == 3 else None
    return data, spacing


_READERS = {".npy": ("NumPy .npy", _read_npy), ".nrrd": ("NRRD", _read_nrrd),
            ".nhdr": ("NRRD", _read_nrrd), ".nii": ("NIfTI", _read_nifti),
            ".nii.gz": ("NIfTI", _read_nifti), ".mhd": ("MetaImage", _read_itk),
            ".mha": ("MetaImage", _read_itk)}


def _load_file(path: Path, spacing, name: str | None) -> Volume:
    where = str(path)
    if not path.exists():
        raise InputError(f"{where}: no such file; expected a volume file "
                         f"({', '.join(SUPPORTED_EXTENSIONS)}) or one of "
                         f"{', '.join(list_sources())}")
    if path.is_dir():
        raise InputError(f"{where}: is a directory; expected a volume file "
                         f"({', '.join(SUPPORTED_EXTENSIONS)})")
    ext = _extension(path)
    if ext is not None and path.stat().st_size == 0:
        raise InputError(f"{where}: the file is empty; expected a volume file")
    if ext is None:
        raise InputError(f"{where}: unknown file type; expected one of "
                         f"{', '.join(SUPPORTED_EXTENSIONS)}")
    fmt, reader = _READERS[ext]
    try:
        data, file_spacing = reader(path)
    except InputError:
        raise
    except _library_errors() as exc:
        raise InputError(f"{where}: could not read as {fmt} (corrupt, truncated or not a "
                         f"{fmt} file): {_reason(exc)}") from exc
    data = np.asarray(data)
    if data.dtype.names is not None or data.dtype.kind not in "biuf":
        raise InputError(f"{where}: expected numeric (integer or float) voxel data, "
                         f"got dtype {data.dtype}")
    if data.ndim != 3:
        raise InputError(f"{where}: expected a 3-D volume (z, y, x), got {data.ndim}-D data "
                         f"with shape {data.shape}")
    if spacing is None:
        if file_spacing is None:
            file_spacing = (1.0, 1.0, 1.0)
        sp = tuple(float(s) for s in file_spacing)
        if len(sp) != 3 or not all(np.isfinite(s) and s > 0 for s in sp):
            raise InputError(f"{where}: the header gives spacing (dz, dy, dx) = {sp}; expected "
                             f"three positive finite numbers (or pass spacing=...)")
        spacing = sp
    vol = make_volume(data, spacing, name=name or _stem(path, ext), what=where)
    vol.meta.update(source="file", path=where, format=fmt, dtype=str(data.dtype))
    return vol


def load_volume(source, spacing=None, name: str | None = None) -> Volume:
    """Load a volume source as a validated :class:`methods.volume.Volume` (float32, (z, y, x)).

    ``source`` is a built-in phantom name (:data:`bench.volumes.phantoms.PHANTOMS`: its default
    volume), a known real volume name (:data:`KNOWN_VOLUMES`, under :func:`data_root`) or a path to
    a ``.npy``, ``.nrrd``/``.nhdr``, ``.nii``/``.nii.gz`` or ``.mhd``/``.mha`` file (see the module
    docstring for axis order and spacing). ``spacing`` (dz, dy, dx) overrides the file's or the
    known volume's spacing; a phantom's spacing is part of its analytic field and cannot be changed.
    ``name`` labels the volume (default: the phantom / known name or the file stem).

    Bad input raises :class:`methods.errors.InputError` naming the source and what was expected:
    a missing file, a directory, an unknown extension, a corrupt or truncated file (with the
    library's reason), data that are not 3-D or not numeric, NaN/Inf, bad spacing.
    """
    if isinstance(source, os.PathLike):
        source = os.fspath(source)
    if not isinstance(source, str) or not source:
        raise InputError(f"volume source: expected a file path or one of "
                         f"{', '.join(list_sources())}, got {source!r}")
    if source in PHANTOMS:
        phantom = PHANTOMS[source]
        if spacing is not None:
            try:
                same = np.allclose(np.asarray(spacing, dtype=np.float64), phantom.spacing)
            except (TypeError, ValueError):
                same = False
            if not same:
                raise InputError(f"spacing: phantom {source!r} has fixed spacing "
                                 f"{phantom.spacing} (its analytic field depends on it), "
                                 f"got {spacing!r}")
        vol = phantom.volume()
        if name:
            vol = make_volume(vol.values, vol.spacing, name=name, what=f"phantom {source!r}")
            vol.meta.update(source="phantom", phantom=source, default_iso=phantom.default_iso)
        return vol
    if source in KNOWN_VOLUMES:
        rel, known_spacing = KNOWN_VOLUMES[source][:2]
        path = data_root() / rel
        if not path.is_file():
            raise InputError(f"{source}: expected the data file {str(path)!r}, which does not "
                             f"exist (see {rel.split('/')[0]}/PROVENANCE.txt)")
        vol = _load_file(path, known_spacing if spacing is None else spacing, name or source)
        vol.meta.update(source="known", known=source)
        return vol
    return _load_file(Path(source).expanduser(), spacing, name)


def parse_prefilter(text) -> float | None:
    """The Gaussian sigma (in full-resolution voxels) of a prefilter ``"none"`` (None) or
    ``"gaussian:SIGMA"`` (SIGMA > 0), or :class:`InputError`."""
    if text is None or text == "none":
        return None
    kind, _, arg = str(text).partition(":")
    try:
        sigma = float(arg)
    except ValueError:
        sigma = float("nan")
    if kind != "gaussian" or not (np.isfinite(sigma) and sigma > 0):
        raise InputError(f"prefilter: expected 'none' or 'gaussian:SIGMA' with SIGMA > 0 "
                         f"(full-resolution voxels), got {text!r}")
    return sigma


def decimate_volume(full: Volume, decimate: int, prefilter="none") -> tuple[Volume, Volume]:
    """Truth by decimation (module docstring): ``(S, full_trimmed)``.

    ``full`` is trimmed to ``(n - 1) D + 1`` samples per axis, n = ``(N - 1) // D + 1``;
    S = ``filtered[::D, ::D, ::D]`` with spacing ``full.spacing * D``, where ``filtered`` is the
    trimmed data, or its Gaussian blur (:func:`scipy.ndimage.gaussian_filter`, sigma in full
    voxels, ``mode='nearest'``, an antialiasing filter) for ``prefilter="gaussian:SIGMA"``.
    The trimmed full volume is returned unfiltered: it is the truth the reference is built from.
    """
    d = decimate
    if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
        raise InputError(f"decimate: expected an integer >= 1, got {decimate!r}")
    d = int(d)
    sigma = parse_prefilter(prefilter)
    n = [(m - 1) // d + 1 for m in full.shape]
    if min(n) < 2:
        raise InputError(f"decimate: {full.name} {full.shape} has too few samples for every "
                         f"{d}th sample (need at least {d + 1} per axis)")
    trimmed = full.values[tuple(slice(0, (k - 1) * d + 1) for k in n)]
    src = trimmed
    if sigma is not None:
        from scipy import ndimage
        src = ndimage.gaussian_filter(trimmed.astype(np.float64), sigma, mode="nearest")
    full_t = make_volume(trimmed, full.spacing, name=full.name, what=full.name)
    full_t.meta.update(full.meta)
    s = make_volume(src[::d, ::d, ::d], tuple(x * d for x in full.spacing), name=full.name,
                    what=full.name)
    s.meta.update(full.meta)
    s.meta.update(decimate=d, prefilter=prefilter or "none", full_shape=list(full_t.shape),
                  source_shape=list(full.shape))
    return s, full_t


def negated(vol: Volume) -> Volume:
    """``vol`` with its values negated (``meta["inverted"]``): the solid {f < iso} of the
    volume is {-f > -iso} of this one (``--invert``, the scene key ``invert``)."""
    from dataclasses import replace
    return replace(vol, values=-vol.values, meta={**vol.meta, "inverted": True})
