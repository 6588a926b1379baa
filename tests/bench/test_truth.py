"""Truth by decimation, the neutral reference and the "judged by its own interpolant" flags
(issue 11, items 1 and 2): known answers, real components, real files."""

import json

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.study import tasks
from isobench.bench.study.cache import Cache
from isobench.bench.study.matrix import run_matrix
from isobench.bench.study.scenes import scene_from_dict
from isobench.bench.volumes.phantoms import PHANTOMS
from isobench.bench.volumes.sources import data_root, decimate_volume
from isobench.methods.errors import InputError
from isobench.methods.volume import make_volume
from isobench.metrics.fields import QuinticSplineField

try:
    data_root()
    HAVE_DATA = True
except InputError:
    HAVE_DATA = False


def _blob(tmp_path, shape=(25, 29, 27), spacing=None):
    """A smooth anisotropic blob in a .npy file (no phantom: data)."""
    idx = np.stack(np.meshgrid(*(np.arange(n, dtype=float) for n in shape), indexing="ij"), -1)
    c = (np.array(shape) - 1) / 2
    r2 = (((idx - c) / (np.array(shape) / 3.2)) ** 2).sum(-1)
    vals = np.exp(-r2) + 0.05 * np.sin(idx[..., 2] / 2.0)
    path = tmp_path / "blob.npy"
    np.save(path, vals.astype(np.float32))
    return path


@pytest.mark.parametrize("name, d", [("skull", 2), ("marschner-lobb", 2), ("torus", 3)])
def test_decimating_a_phantom_gives_the_coarse_phantom_exactly(name, d):
    ph = PHANTOMS[name]
    n = np.asarray(ph.default_shape)
    full = ph.volume(tuple((n - 1) * d + 1))
    s, trimmed = decimate_volume(full, d)
    direct = ph.volume(tuple(n))
    np.testing.assert_array_equal(s.values, direct.values)
    assert trimmed.shape == full.shape and s.spacing == tuple(x * d for x in full.spacing)
    # one world frame: S index i is full index D i (the phantom's fields agree there)
    i = np.array([[0, 0, 0], [3, 5, 7], list(n - 1)], float)
    f_s = ph.field(tuple(n)).value(i * s.world_scale)
    f_full = ph.field(full.shape).value(i * d * full.world_scale)
    np.testing.assert_allclose(f_s, f_full, rtol=0, atol=1e-12)


def test_decimation_trims_so_the_boxes_agree():
    rng = np.random.default_rng(0)
    full = make_volume(rng.normal(size=(10, 9, 8)), (2.0, 1.0, 0.5))
    s, trimmed = decimate_volume(full, 3)
    assert s.shape == (4, 3, 3) and trimmed.shape == (10, 7, 7)
    np.testing.assert_array_equal(s.values, full.values[::3, :7:3, :7:3])
    box_s = (np.array(s.shape) - 1) * np.array(s.spacing)
    box_full = (np.array(trimmed.shape) - 1) * np.array(trimmed.spacing)
    np.testing.assert_array_equal(box_s, box_full)
    # the full data's field in S's world frame takes S's values at S's grid points
    fld = QuinticSplineField(trimmed.values, s.world_scale / 3)
    idx = np.stack(np.meshgrid(*(np.arange(k) for k in s.shape), indexing="ij"), -1)
    pts = idx.reshape(-1, 3) * s.world_scale
    np.testing.assert_allclose(fld.value(pts), s.values.ravel(), atol=1e-5)


def test_prefilter_blurs_before_decimating():
    from scipy import ndimage
    rng = np.random.default_rng(1)
    full = make_volume(rng.normal(size=(9, 9, 9)))
    s, trimmed = decimate_volume(full, 2, "gaussian:1.0")
    want = ndimage.gaussian_filter(full.values.astype(float), 1.0, mode="nearest")[::2, ::2, ::2]
    np.testing.assert_allclose(s.values, want, rtol=1e-6)
    np.testing.assert_array_equal(trimmed.values, full.values)    # the truth stays unfiltered
    with pytest.raises(InputError, match="prefilter"):
        decimate_volume(full, 2, "box:2")


def test_scene_defaults_and_checks(tmp_path):
    path = str(_blob(tmp_path))
    sc = scene_from_dict({"volume": path, "iso": 0.5})
    assert (sc.decimate, sc.reference, sc.ref_factor, sc.frames) == (2, "decimated", 2, 6)
    assert sc.rotate == (30.0, 20.0, 0.0)
    sc = scene_from_dict({"volume": path, "iso": 0.5, "decimate": 1})
    assert sc.reference == "neutral" and sc.ref_factor == 4
    ph = scene_from_dict({"volume": "marschner-lobb"})
    assert ph.reference == "analytic" and ph.rotate == (160.0, 40.0, 0.0) and ph.zoom == 1.6
    for bad, needle in [({"volume": "skull", "decimate": 2}, "analytic truth"),
                        ({"volume": path, "iso": 0.5, "decimate": 1,
                          "reference": "decimated"}, "decimate >= 2"),
                        ({"volume": path, "iso": 0.5, "prefilter": "gauss"}, "prefilter"),
                        ({"volume": path, "iso": 0.5, "decimate": 0}, "decimate")]:
        with pytest.raises(InputError, match=needle):
            scene_from_dict(bad)


def _counting(monkeypatch, module, name, counter):
    real = getattr(module, name)

    def wrapper(*args, **kwargs):
        counter[name] = counter.get(name, 0) + 1
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)


@pytest.mark.parametrize("reference, expect_calls", [("decimated", False), ("neutral", False),
                                                     ("catmull-rom", True)])
def test_reference_never_calls_the_catmull_rom_sampler(tmp_path, monkeypatch, reference,
                                                       expect_calls):
    import isobench.methods.field as field_mod
    import isobench.methods.resamplers.catmull_rom as cr_mod
    import isobench.metrics.reference as ref_mod
    calls = {}
    _counting(monkeypatch, ref_mod, "catmull_rom_fine_sampler", calls)
    _counting(monkeypatch, cr_mod, "resample_catmull_rom", calls)
    _counting(monkeypatch, field_mod, "CatmullRomField", calls)
    sc = scene_from_dict({"volume": str(_blob(tmp_path)), "iso": 0.5, "reference": reference,
                          "decimate": 1 if reference == "neutral" else 2,
                          "methods": ["trilinear/trilinear"], "size": 32})
    mesh, cached = tasks._reference_mesh(sc, Cache(tmp_path / "cache"))
    assert not cached and len(mesh.triangles) > 100
    assert bool(calls) == expect_calls, calls
    # the decimated mesh is marching cubes of the full samples: on the full grid's box
    if reference == "decimated":
        assert tuple(mesh.stats["fine_shape"]) == (25, 29, 27)


def _tiny_run(tmp_path, reference, decimate):
    sc = scene_from_dict({"name": f"blob-{reference}", "volume": str(_blob(tmp_path)),
                          "iso": 0.5, "reference": reference, "decimate": decimate,
                          "size": 40, "sweeps": False,
                          "methods": ["trilinear/trilinear", "catmull-rom/trilinear",
                                      "trilinear/tricubic", "marching-cubes/embree@factor=1",
                                      "marching-cubes/embree@factor=2"],
                          "camera": {"frames": 2}})
    out = tmp_path / f"out-{reference}"
    results = run_matrix([sc], out, progress=False)
    return results, (out / "index.html").read_text()


def test_shared_interpolant_is_flagged_in_results_and_html(tmp_path):
    results, html = _tiny_run(tmp_path, "catmull-rom", 2)
    flags = {r["label"]: r["judged_by_own_interpolant"] for r in results["records"]}
    assert flags == {"trilinear/trilinear": False, "catmull-rom/trilinear": True,
                     "trilinear/tricubic": True, "marching-cubes/embree@factor=1": False,
                     "marching-cubes/embree@factor=2": True}
    ref = results["scenes"][0]["reference"]
    assert ref["kind"] == "catmull-rom"
    assert sorted(ref["shares_interpolant_with"]) == sorted(k for k, v in flags.items() if v)
    on_disk = json.loads((tmp_path / "out-catmull-rom" / "results.json").read_text())
    assert on_disk["scenes"][0]["reference"] == ref
    for label, flagged in flags.items():
        row = html[html.index(f'<td class="label">{label} <span'):][:600]
        assert ("judged by its own interpolant" in row.split("</td>")[0]) == flagged, label


def test_decimated_scene_flags_nothing_and_names_the_full_data(tmp_path):
    results, html = _tiny_run(tmp_path, "decimated", 2)
    assert not any(r["judged_by_own_interpolant"] for r in results["records"])
    ref = results["scenes"][0]["reference"]
    assert ref["kind"] == "decimated" and ref["shares_interpolant_with"] == []
    assert ref["built_from"].startswith("full-resolution data (25×29×27")
    assert "every 2nd sample (13×15×14)" in ref["built_from"]
    assert "Reference: full-resolution data (25×29×27" in html
    assert "judged by its own interpolant</span>" not in html
    assert results["scenes"][0]["shape"] == [13, 15, 14]


@pytest.mark.skipif(not HAVE_DATA, reason="needs ../shared/data (cthead)")
def test_cthead_decimated_catmull_rom_has_nonzero_error(capsys):
    assert main(["score", "cthead", "--resample", "catmull-rom", "--trace", "tricubic",
                 "--size", "64", "--frames", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reference"]["kind"] == "decimated"
    assert out["reference"]["shape"] == [99, 255, 255]
    assert out["params"]["shape"] == [50, 128, 128]
    m = out["metrics"]
    for k in ("sobel_energy", "flicker", "depth_err_mean", "depth_err_p95",
              "normal_err_deg_mean", "delta_e_mean", "delta_e_p95", "flip_mean"):
        assert m[k] is not None and m[k] > 0, k
    assert m["coverage_fp"] + m["coverage_fn"] > 0


def test_decimated_truth_of_a_band_limited_phantom_agrees_with_its_analytic_truth(tmp_path,
                                                                                  capsys):
    """The skull phantom sampled at full resolution (135 x 127 x 127) and saved as data: its
    decimated truth (the methods see 68 x 64 x 64, the phantom's own grid) scores a method as
    the analytic field does; a misaligned world frame would not."""
    path = tmp_path / "skull-full.npy"
    np.save(path, PHANTOMS["skull"].volume((135, 127, 127)).values)
    common = ["--resample", "catmull-rom", "--trace", "tricubic", "--size", "64",
              "--rotate", "30,20,0", "--zoom", "1.4", "--json"]
    docs = []
    for argv in (["score", str(path), "--iso", "1500"], ["score", "skull"]):
        assert main(argv + common) == 0
        docs.append(json.loads(capsys.readouterr().out))
    dec, ana = docs
    assert dec["reference"]["kind"] == "decimated" and ana["reference"]["kind"] == "analytic"
    assert dec["params"]["shape"] == ana["params"]["shape"] == [68, 64, 64]
    assert abs(dec["metrics"]["depth_err_mean"] - ana["metrics"]["depth_err_mean"]) < 0.02
    assert dec["metrics"]["depth_err_mean"] < 0.06
    assert abs(dec["metrics"]["normal_err_deg_mean"] - ana["metrics"]["normal_err_deg_mean"]) \
        < 0.5


def test_run_decimate_applies_to_the_volumes_on_the_command_line(tmp_path):
    from isobench.bench.study.scene_files import resolve
    path = str(_blob(tmp_path))
    (tmp_path / "s.toml").write_text(f'volume = "{path}"\niso = 0.5\ndecimate = 2\n')
    a, b = resolve([path, str(tmp_path / "s.toml")], {"iso": 0.5},
                   {"decimate": 3, "prefilter": "gaussian:0.7"})
    assert (a.decimate, a.prefilter, a.ref_factor) == (3, "gaussian:0.7", 3)
    assert (b.decimate, b.prefilter) == (2, "none")
    with pytest.raises(InputError, match="analytic truth"):
        resolve(["torus"], {}, {"decimate": 2})
