"""Tests of bench/volumes.py with real files written by each format's own library.

The array is anisotropic, (5, 6, 7) (z, y, x) with spacing (1.5, 2.0, 3.2) (dz, dy, dx), so an axis
or spacing mix-up fails.
"""

from __future__ import annotations

import os
from pathlib import Path

import nibabel as nib
import nrrd
import numpy as np
import pytest
import SimpleITK as sitk

import isobench.bench.volumes.sources as volumes
from isobench.bench.volumes.phantoms import PHANTOMS
from isobench.bench.volumes.sources import (
    SUPPORTED_EXTENSIONS,
    data_root,
    list_sources,
    load_volume,
)
from isobench.methods.errors import InputError

SHAPE = (5, 6, 7)
SPACING = (1.5, 2.0, 3.2)            # (dz, dy, dx)
DTYPES = [np.uint8, np.int16, np.uint16, np.float64]


def make_array(dtype, shape=SHAPE):
    """Distinct values per voxel (within the dtype's range), so any transpose or flip shows."""
    n = int(np.prod(shape))
    vals = (np.arange(n) * 7) % 251 if np.dtype(dtype).itemsize == 1 else np.arange(n) * 13 - 50
    if np.dtype(dtype).kind == "u":
        vals = np.abs(vals)
    vals = vals.astype(dtype).reshape(shape)
    if np.dtype(dtype).kind == "f":
        vals = vals + 0.25
    return vals


# --- writers: each writes arr (z, y, x) with spacing (dz, dy, dx), returns the path to load ---

def write_npy(d: Path, arr, spacing):
    p = d / "vol.npy"
    np.save(p, arr)
    return p


def write_nrrd_directions(d: Path, arr, spacing):
    """'space directions' rows are per file axis (x, y, z); rotate them so only norms count."""
    p = d / "vol.nrrd"
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    dirs = np.diag(spacing[::-1]) @ rot.T
    nrrd.write(str(p), arr, {"space": "left-posterior-superior", "space directions": dirs},
               index_order="C")
    return p


def write_nrrd_spacings(d: Path, arr, spacing):
    p = d / "vol.nrrd"
    nrrd.write(str(p), arr, {"spacings": list(spacing[::-1])}, index_order="C")
    return p


def write_nhdr(d: Path, arr, spacing):
    p = d / "vol.nhdr"
    nrrd.write(str(p), arr, {"spacings": list(spacing[::-1]), "encoding": "raw"},
               detached_header=True, index_order="C")
    return p


def _nifti(arr, spacing):
    affine = np.diag([*spacing[::-1], 1.0])
    return nib.Nifti1Image(np.asarray(arr).transpose(2, 1, 0), affine)


def write_nii(d: Path, arr, spacing):
    p = d / "vol.nii"
    nib.save(_nifti(arr, spacing), str(p))
    return p


def write_niigz(d: Path, arr, spacing):
    p = d / "vol.nii.gz"
    nib.save(_nifti(arr, spacing), str(p))
    return p


def _itk(arr, spacing):
    img = sitk.GetImageFromArray(arr)
    img.SetSpacing(tuple(float(s) for s in spacing[::-1]))
    return img


def write_mhd(d: Path, arr, spacing):
    p = d / "vol.mhd"
    sitk.WriteImage(_itk(arr, spacing), str(p))
    return p


def write_mha(d: Path, arr, spacing):
    p = d / "vol.mha"
    sitk.WriteImage(_itk(arr, spacing), str(p))
    return p


WRITERS = {"npy": write_npy, "nrrd-directions": write_nrrd_directions,
           "nrrd-spacings": write_nrrd_spacings, "nhdr": write_nhdr, "nii": write_nii,
           "nii.gz": write_niigz, "mhd": write_mhd, "mha": write_mha}


@pytest.mark.parametrize("fmt", list(WRITERS))
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda t: np.dtype(t).name)
def test_round_trip_values_axes_and_spacing(tmp_path, fmt, dtype):
    arr = make_array(dtype)
    path = WRITERS[fmt](tmp_path, arr, SPACING)
    vol = load_volume(str(path))
    assert vol.shape == SHAPE
    assert vol.values.dtype == np.float32
    np.testing.assert_array_equal(vol.values, arr.astype(np.float32))
    want = (1.0, 1.0, 1.0) if fmt == "npy" else SPACING
    np.testing.assert_allclose(vol.spacing, want, rtol=1e-12)
    assert vol.name == "vol"
    assert vol.meta["path"] == str(path)


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_spacing_argument_overrides_the_file(tmp_path, fmt):
    path = WRITERS[fmt](tmp_path, make_array(np.int16), SPACING)
    vol = load_volume(path, spacing=(0.5, 0.25, 4.0), name="custom")
    assert vol.spacing == (0.5, 0.25, 4.0)
    assert vol.name == "custom"


def test_npy_big_endian_and_bool(tmp_path):
    arr = make_array(np.int16).astype(">i2")
    np.save(tmp_path / "be.npy", arr)
    np.testing.assert_array_equal(load_volume(tmp_path / "be.npy").values, arr.astype(np.float32))
    np.save(tmp_path / "b.npy", make_array(np.uint8) > 100)
    assert load_volume(tmp_path / "b.npy").value_range == (0.0, 1.0)


# --- corrupt and truncated files ---------------------------------------------------------------

CORRUPT_NAMES = ["vol.npy", "vol.nrrd", "vol.nhdr", "vol.nii", "vol.nii.gz", "vol.mhd", "vol.mha"]


@pytest.mark.parametrize("fname", CORRUPT_NAMES)
def test_garbage_bytes_rejected(tmp_path, fname):
    p = tmp_path / fname
    p.write_bytes(np.random.default_rng(7).integers(0, 256, 600, dtype=np.uint8).tobytes())
    with pytest.raises(InputError) as exc:
        load_volume(str(p))
    assert str(p) in str(exc.value)
    assert "could not read" in str(exc.value)


TRUNCATE = {  # writer, file to cut in half (relative to the loaded path's folder)
    "npy": (write_npy, "vol.npy"),
    "nrrd": (write_nrrd_spacings, "vol.nrrd"),
    "nhdr-header": (write_nhdr, "vol.nhdr"),
    "nhdr-data": (write_nhdr, "vol.raw"),
    "nii": (write_nii, "vol.nii"),
    "nii.gz": (write_niigz, "vol.nii.gz"),
    "mhd-header": (write_mhd, "vol.mhd"),
    "mhd-data": (write_mhd, "vol.raw"),
    "mha": (write_mha, "vol.mha"),
}


@pytest.mark.parametrize("case", list(TRUNCATE))
@pytest.mark.parametrize("shape", [SHAPE, (20, 31, 27)], ids=["small", "large"])
def test_truncated_file_rejected(tmp_path, case, shape):
    writer, cut = TRUNCATE[case]
    rng = np.random.default_rng(5)
    arr = rng.integers(0, 4000, shape).astype(np.int16)       # random: gzip cannot shrink it
    path = writer(tmp_path, arr, SPACING)
    target = tmp_path / cut
    assert target.is_file(), sorted(os.listdir(tmp_path))
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError) as exc:
        load_volume(str(path))
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("fname", CORRUPT_NAMES)
def test_empty_file_rejected(tmp_path, fname):
    p = tmp_path / fname
    p.write_bytes(b"")
    with pytest.raises(InputError, match="empty"):
        load_volume(str(p))


def test_npz_under_npy_name_rejected(tmp_path):
    p = tmp_path / "vol.npz"
    np.savez(p, a=make_array(np.uint8))
    q = tmp_path / "vol.npy"
    p.rename(q)
    with pytest.raises(InputError, match="npz"):
        load_volume(q)


# --- wrong shape, NaN, non-numeric -------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["npy", "nrrd-spacings", "nii", "mhd"])
def test_two_dimensional_data_rejected(tmp_path, fmt):
    arr = make_array(np.int16)[0]
    if fmt == "npy":
        path = tmp_path / "vol.npy"
        np.save(path, arr)
    elif fmt == "nrrd-spacings":
        path = tmp_path / "vol.nrrd"
        nrrd.write(str(path), arr, {"spacings": [1.0, 1.0]}, index_order="C")
    elif fmt == "nii":
        path = tmp_path / "vol.nii"
        nib.save(nib.Nifti1Image(arr.T, np.eye(4)), str(path))
    else:
        path = tmp_path / "vol.mhd"
        sitk.WriteImage(sitk.GetImageFromArray(arr), str(path))
    with pytest.raises(InputError, match="3-D") as exc:
        load_volume(path)
    assert str(path) in str(exc.value)


def test_four_dimensional_npy_rejected(tmp_path):
    np.save(tmp_path / "v.npy", np.zeros((2, 3, 4, 5)))
    with pytest.raises(InputError, match="3-D"):
        load_volume(tmp_path / "v.npy")


def test_nifti_unit_time_axis_is_dropped_but_real_4d_rejected(tmp_path):
    arr = make_array(np.int16)
    img = nib.Nifti1Image(arr.transpose(2, 1, 0)[..., None], np.diag([*SPACING[::-1], 1.0]))
    nib.save(img, str(tmp_path / "t1.nii"))
    vol = load_volume(tmp_path / "t1.nii")
    np.testing.assert_array_equal(vol.values, arr)
    np.testing.assert_allclose(vol.spacing, SPACING)
    img2 = nib.Nifti1Image(np.zeros((7, 6, 5, 2), np.int16), np.eye(4))
    nib.save(img2, str(tmp_path / "t2.nii"))
    with pytest.raises(InputError, match="3-D"):
        load_volume(tmp_path / "t2.nii")


def test_axis_of_one_sample_rejected(tmp_path):
    np.save(tmp_path / "v.npy", np.zeros((1, 6, 7)))
    with pytest.raises(InputError, match="at least 2"):
        load_volume(tmp_path / "v.npy")


@pytest.mark.parametrize("fmt", ["npy", "nrrd-spacings", "nii", "mha"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_and_inf_rejected(tmp_path, fmt, bad):
    arr = make_array(np.float64)
    arr[2, 3, 4] = bad
    path = WRITERS[fmt](tmp_path, arr, SPACING)
    with pytest.raises(InputError, match="finite") as exc:
        load_volume(path)
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("arr", [
    np.full(SHAPE, "ab"),
    np.zeros(SHAPE, dtype=[("a", "<i4"), ("b", "<f4")]),
    np.zeros(SHAPE, dtype=np.complex64),
    np.zeros(SHAPE, dtype="datetime64[s]"),
], ids=["strings", "structured", "complex", "datetime"])
def test_non_numeric_npy_rejected(tmp_path, arr):
    path = tmp_path / "v.npy"
    np.save(path, arr)
    with pytest.raises(InputError, match="numeric") as exc:
        load_volume(path)
    assert str(path) in str(exc.value)


def test_object_npy_refused_without_pickle(tmp_path):
    path = tmp_path / "v.npy"
    arr = np.empty(SHAPE, dtype=object)
    arr[...] = 1
    np.save(path, arr, allow_pickle=True)
    with pytest.raises(InputError, match="pickle") as exc:
        load_volume(path)
    assert str(path) in str(exc.value)


def test_vector_image_rejected(tmp_path):
    img = sitk.GetImageFromArray(np.zeros((*SHAPE, 3), np.float32), isVector=True)
    sitk.WriteImage(img, str(tmp_path / "v.mha"))
    with pytest.raises(InputError, match="scalar"):
        load_volume(tmp_path / "v.mha")


# --- bad spacing in headers --------------------------------------------------------------------

def _nrrd_spacings(d, spacing_xyz):
    p = d / "s.nrrd"
    nrrd.write(str(p), make_array(np.uint8), {"spacings": spacing_xyz}, index_order="C")
    return p


def _nrrd_zero_direction(d):
    p = d / "s.nrrd"
    nrrd.write(str(p), make_array(np.uint8), {"space": "left-posterior-superior",
                                               "space directions": np.diag([0.0, 2.0, 1.5])},
               index_order="C")
    return p


def _nii_pixdim(d, pixdim_xyz):
    p = d / "s.nii"
    img = nib.Nifti1Image(make_array(np.uint8).T, None)
    img.header["pixdim"][1:4] = pixdim_xyz
    nib.save(img, str(p))
    return p


def _mhd_spacing(d, text):
    p = d / "s.mhd"
    sitk.WriteImage(_itk(make_array(np.uint8), SPACING), str(p))
    lines = [f"ElementSpacing = {text}" if ln.startswith("ElementSpacing") else ln
             for ln in p.read_text().splitlines()]
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize("make", [
    lambda d: _nrrd_spacings(d, [0.0, 2.0, 1.5]),
    lambda d: _nrrd_spacings(d, [-3.2, 2.0, 1.5]),
    _nrrd_zero_direction,
    lambda d: _nii_pixdim(d, [0.0, 2.0, 1.5]),
    lambda d: _nii_pixdim(d, [-3.2, 2.0, 1.5]),
    lambda d: _mhd_spacing(d, "-3.2 2 1.5"),
    lambda d: _mhd_spacing(d, "0 2 1.5"),
], ids=["nrrd-zero", "nrrd-negative", "nrrd-zero-direction", "nii-zero", "nii-negative",
        "mhd-negative", "mhd-zero"])
def test_bad_header_spacing_rejected(tmp_path, make):
    path = make(tmp_path)
    with pytest.raises(InputError, match="spacing") as exc:
        load_volume(path)
    assert str(path) in str(exc.value)


def test_bad_header_spacing_can_be_overridden(tmp_path):
    path = _nrrd_spacings(tmp_path, [-3.2, 2.0, 1.5])
    assert load_volume(path, spacing=SPACING).spacing == SPACING


@pytest.mark.parametrize("spacing", [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0), "abc",
                                     (1.0, np.nan, 1.0)])
def test_bad_spacing_argument_rejected(tmp_path, spacing):
    path = write_npy(tmp_path, make_array(np.uint8), SPACING)
    with pytest.raises(InputError, match="spacing"):
        load_volume(path, spacing=spacing)


# --- paths ---------------------------------------------------------------------------------------

def test_missing_file(tmp_path):
    p = tmp_path / "nope.nrrd"
    with pytest.raises(InputError, match="no such file") as exc:
        load_volume(str(p))
    assert str(p) in str(exc.value)


def test_directory_rejected(tmp_path):
    d = tmp_path / "dir.nrrd"
    d.mkdir()
    with pytest.raises(InputError, match="directory") as exc:
        load_volume(str(d))
    assert str(d) in str(exc.value)


def test_unknown_extension_lists_supported(tmp_path):
    p = tmp_path / "vol.vti"
    p.write_text("<VTKFile/>")
    with pytest.raises(InputError) as exc:
        load_volume(str(p))
    msg = str(exc.value)
    assert str(p) in msg
    for ext in SUPPORTED_EXTENSIONS:
        assert ext in msg


def test_extension_is_case_insensitive(tmp_path):
    arr = make_array(np.uint8)
    np.save(tmp_path / "vol.npy", arr)
    (tmp_path / "vol.npy").rename(tmp_path / "VOL.NPY")
    np.testing.assert_array_equal(load_volume(tmp_path / "VOL.NPY").values, arr)


@pytest.mark.parametrize("source", [None, 3, "", b"x.npy"])
def test_bad_source_type(source):
    with pytest.raises(InputError, match="volume source"):
        load_volume(source)


# --- phantoms and known volumes --------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_phantom_names(name):
    vol = load_volume(name)
    p = PHANTOMS[name]
    assert vol.shape == tuple(p.default_shape)
    np.testing.assert_array_equal(vol.values, p.volume().values)
    assert vol.name == name
    assert load_volume(name, name="x").name == "x"
    assert load_volume(name, spacing=p.spacing).spacing == tuple(p.spacing)


def test_phantom_spacing_cannot_change():
    with pytest.raises(InputError, match="spacing"):
        load_volume("sphere", spacing=(2.0, 1.0, 1.0))


def test_list_sources():
    src = list_sources()
    for name in [*PHANTOMS, "headsq", "neghip"]:
        assert name in src


def _shared_data_or_skip() -> Path:
    try:
        root = data_root()
    except InputError as exc:
        pytest.skip(f"real volumes not available (../shared/data absent): {exc}")
    if not (root / "headsq" / "headsq_quarter.npy").is_file():
        pytest.skip(f"real volumes not available: no headsq/headsq_quarter.npy under {root}")
    return root


def test_headsq_loads(monkeypatch):
    monkeypatch.delenv("ISOBENCH_DATA", raising=False)
    _shared_data_or_skip()
    vol = load_volume("headsq")
    assert vol.shape == (93, 64, 64)
    assert vol.spacing == (1.5, 3.2, 3.2)
    assert vol.name == "headsq"
    lo, hi = vol.value_range
    assert lo >= 0.0 and hi == 3926.0          # PROVENANCE.txt: value range 0..3926
    assert load_volume("headsq", spacing=(1.0, 1.0, 1.0)).spacing == (1.0, 1.0, 1.0)


def test_neghip_loads(monkeypatch):
    monkeypatch.delenv("ISOBENCH_DATA", raising=False)
    root = _shared_data_or_skip()
    if not (root / "neghip" / "neghip.npy").is_file():
        pytest.skip(f"neghip not available under {root}")
    vol = load_volume("neghip")
    assert vol.shape == (66, 66, 66) and vol.spacing == (1.0, 1.0, 1.0)


def test_isobench_data_env(tmp_path, monkeypatch):
    arr = make_array(np.uint16, (4, 5, 6))
    (tmp_path / "headsq").mkdir()
    np.save(tmp_path / "headsq" / "headsq_quarter.npy", arr)
    monkeypatch.setenv("ISOBENCH_DATA", str(tmp_path))
    vol = load_volume("headsq")
    np.testing.assert_array_equal(vol.values, arr)
    assert vol.spacing == (1.5, 3.2, 3.2)
    with pytest.raises(InputError, match="neghip.npy"):      # root present, file missing
        load_volume("neghip")
    monkeypatch.setenv("ISOBENCH_DATA", str(tmp_path / "missing"))
    with pytest.raises(InputError, match="ISOBENCH_DATA") as exc:
        load_volume("headsq")
    assert str(tmp_path / "missing") in str(exc.value)


def test_missing_data_root_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.delenv("ISOBENCH_DATA", raising=False)
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    monkeypatch.setattr(volumes, "_REPO_ROOT", tmp_path / "repo")
    with pytest.raises(InputError, match="looked in") as exc:
        load_volume("headsq")
    msg = str(exc.value)
    assert str((work / ".." / "shared" / "data").resolve()) in msg
    assert str((tmp_path / "shared" / "data").resolve()) in msg
