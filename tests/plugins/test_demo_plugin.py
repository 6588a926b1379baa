"""The registries' seams, proven by a real out-of-tree plugin (``isobench-demo``): a resampler
with its own parameter and a 6-tap tracer with its own proven bound render, resample sparsely
(images bit-equal to dense), run in the matrix, appear in ``isobench methods``, the report and
``check`` -- with no edit in the project for them."""

import json
import subprocess
import sys

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.render import render, resample
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def keys_kernel(x):
    """Keys (1981), eq. (27): the 6-point cubic convolution kernel, written out anew."""
    x = np.abs(np.asarray(x, np.float64))
    return np.select(
        [x < 1, x < 2, x < 3],
        [4 / 3 * x**3 - 7 / 3 * x**2 + 1,
         -7 / 12 * x**3 + 3 * x**2 - 59 / 12 * x + 15 / 6,
         1 / 12 * x**3 - 2 / 3 * x**2 + 21 / 12 * x - 3 / 2], 0.0)


@pytest.fixture(scope="module")
def keys6(demo_env):
    from isobench_demo import keys6
    return keys6


# -- the tracer's interpolant and its bound -------------------------------------------------

def test_keys6_weights_are_keys_kernel_and_reproduce_cubics(keys6):
    out = np.empty(6)
    dout = np.empty(6)
    for t in np.linspace(0.0, 1.0, 17):
        keys6.weights(t, out)
        taps = np.arange(keys6.LO, keys6.LO + keys6.N_TAPS)
        np.testing.assert_allclose(out, keys_kernel(t - taps), atol=1e-14)
        for n in range(4):           # Keys' kernel is 4th-order: it reproduces cubics
            assert np.dot(out, taps**n) == pytest.approx(t**n, abs=1e-13)
        keys6.dweights(t, dout)
        h = 1e-6                     # the kernel is C1: central differences across its knots
        np.testing.assert_allclose(
            dout, (keys_kernel(t + h - taps) - keys_kernel(t - h - taps)) / (2 * h), atol=1e-5)
    keys6.weights(0.0, out)
    np.testing.assert_array_equal(out, [0, 0, 1, 0, 0, 0])       # interpolating


def test_keys6_overshoot_is_the_bernstein_row_sum_cubed(keys6):
    # Bernstein coefficients of each weight on [0, 1], by solving the Bernstein basis at four
    # points (independent of the module's power-to-Bernstein formula)
    t = np.array([0.0, 1 / 3, 2 / 3, 1.0])
    basis = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t**2 * (1 - t), t**3], 1)
    taps = np.arange(-2, 4)
    values = keys_kernel(t[:, None] - taps[None, :])           # (4 points, 6 taps)
    bern = np.linalg.solve(basis, values)                      # (4 coefficients, 6 taps)
    np.testing.assert_allclose(bern.sum(1), 1.0, atol=1e-12)
    w1 = np.abs(bern).sum(1).max()
    assert w1 == pytest.approx(1.5, abs=1e-12)
    assert keys6.OVERSHOOT == 27 / 8


def _patch(t, cell, u):
    """The keys6 interpolant of T (any axis order) at local (u0, u1, u2) of ``cell``."""
    idx = []
    w = []
    for ax in range(3):
        taps = np.arange(-2, 4)
        idx.append(np.clip(cell[ax] + taps, 0, t.shape[ax] - 1))
        w.append(keys_kernel(u[ax] - taps))
    block = t[np.ix_(*idx)]
    return np.einsum("abc,a,b,c->", block, *w)


def test_keys6_cell_bounds_contain_dense_samples(keys6):
    rng = np.random.default_rng(6)
    t = rng.normal(size=(7, 8, 9)).astype(np.float32)
    t[2:5, 3:6, 4:7] += 4.0                                   # a bump: wide and narrow cells
    lo, hi = keys6.cell_bounds(np.ascontiguousarray(t))
    assert lo.shape == (6, 7, 8) and np.all(lo < hi)
    grid = np.linspace(0.0, 1.0, 5)
    samples = [(a, b, c) for a in grid for b in grid for c in grid]
    worst = 0.0
    for cell in np.ndindex(6, 7, 8):
        vals = np.array([_patch(t, cell, u) for u in samples])
        assert vals.min() >= lo[cell] and vals.max() <= hi[cell], cell
        worst = max(worst, (vals.max() - vals.min()) / (hi[cell] - lo[cell]))
    assert worst > 0.1          # the bound holds the samples and is not vacuous


def test_keys6_cell_bounds_of_partial_rows_match_full(keys6):
    rng = np.random.default_rng(1)
    t = rng.normal(size=(6, 6, 12)).astype(np.float32)
    lo, hi = keys6.cell_bounds(t)
    start = np.full((5, 5), 3, np.int64)
    stop = np.full((5, 5), 9, np.int64)
    lo2 = np.zeros_like(lo)
    hi2 = np.zeros_like(hi)
    keys6.cell_bounds(t, start, stop, lo2, hi2)
    np.testing.assert_array_equal(lo2[:, :, 3:9], lo[:, :, 3:9])
    np.testing.assert_array_equal(hi2[:, :, 3:9], hi[:, :, 3:9])
    assert not lo2[:, :, :3].any() and not lo2[:, :, 9:].any()


# -- the resampler and its parameter --------------------------------------------------------

def _sharp_reference(values, t_to_s, shape, p):
    """sharp-trilinear at every T vertex inside S's box, in numpy (NaN outside it)."""
    k, j, i = np.indices(shape).reshape(3, -1).astype(np.float64)
    s = t_to_s[:3, :3] @ np.stack([k, j, i]) + t_to_s[:3, 3:4]
    n = np.array(values.shape)[:, None]
    inside = np.all((s >= -1e-9) & (s <= n - 1 + 1e-9), axis=0)
    s = np.clip(s, 0, n - 1)
    c = np.minimum(np.floor(s), n - 2).astype(int)
    f = s - c
    f = f**p / (f**p + (1 - f) ** p)
    out = np.zeros(s.shape[1])
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = ((f[0] if dz else 1 - f[0]) * (f[1] if dy else 1 - f[1])
                     * (f[2] if dx else 1 - f[2]))
                out += w * values[c[0] + dz, c[1] + dy, c[2] + dx]
    out[~inside] = np.nan
    return out.reshape(shape)


@pytest.mark.parametrize("p", [1.0, 2.5, 9.0])
def test_sharp_trilinear_matches_numpy(demo_env, p):
    rng = np.random.default_rng(3)
    vol = make_volume(rng.normal(size=(9, 10, 11)))
    res = resample(vol, View(20, 35, 10, 32, 32), "sharp-trilinear", 1.5, "float64",
                   sharpness=p)
    ref = _sharp_reference(vol.values.astype(np.float64), res.t_to_s, res.values.shape, p)
    inside = np.isfinite(ref)
    assert inside.sum() > 1000
    np.testing.assert_allclose(res.values[inside], ref[inside], rtol=1e-12, atol=1e-12)


def test_sharp_trilinear_at_p1_is_trilinear(demo_env):
    rng = np.random.default_rng(4)
    vol = make_volume(rng.normal(size=(8, 9, 10)))
    view = View(10, 50, 0, 24, 24)
    a = resample(vol, view, "sharp-trilinear", 1.3, "float64", sharpness=1.0).values
    b = resample(vol, view, "trilinear", 1.3, "float64").values
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_parameters_are_checked_by_the_spec_and_named(demo_env):
    vol = get_phantom("sphere").volume()
    with pytest.raises(InputError, match="^sharpness: expected a positive number"):
        resample(vol, View(0, 0, 0, 16, 16), "sharp-trilinear", sharpness=-1)
    with pytest.raises(InputError, match="sharpness: expected a number in"):
        resample(vol, View(0, 0, 0, 16, 16), "sharp-trilinear", sharpness=1e3)
    with pytest.raises(InputError, match="sharpness: not a parameter of 'trilinear'"):
        resample(vol, View(0, 0, 0, 16, 16), "trilinear", sharpness=2)


# -- rendering, sparse T ---------------------------------------------------------------------

@pytest.mark.parametrize("resampler,tracer", [("sharp-trilinear", "keys6"),
                                              ("catmull-rom", "keys6"),
                                              ("sharp-trilinear", "tricubic")])
@pytest.mark.parametrize("name,view,factor", [("skull", View(30, -70, 0, 80, 80), 2.0),
                                              ("torus", View(10, 20, 30, 64, 64), 1.0),
                                              ("sphere", View(0, 0, 0, 48, 48), 3.0)])
def test_sparse_images_equal_dense(demo_env, resampler, tracer, name, view, factor):
    ph = get_phantom(name)
    vol = ph.volume()
    dense = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=False)
    sparse = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=True)
    assert sparse.hits.stats["sparse"] == "on"
    assert dense.hits.mask.sum() > 100
    assert np.array_equal(dense.hits.mask, sparse.hits.mask)
    assert np.array_equal(dense.hits.depth[dense.hits.mask], sparse.hits.depth[sparse.hits.mask])
    assert np.array_equal(dense.hits.normal, sparse.hits.normal)
    assert np.array_equal(dense.rgb, sparse.rgb)


def test_keys6_renders_a_sphere_where_it_is(demo_env):
    # Keys' kernel reproduces the sphere's distance field to 4th order: hits at the radius
    ph = get_phantom("sphere")
    vol = ph.volume()
    r = render(vol, ph.default_iso, View(0, 0, 0, 64, 64), "catmull-rom", "keys6", 2.0)
    cat = render(vol, ph.default_iso, View(0, 0, 0, 64, 64), "catmull-rom", "tricubic", 2.0)
    both = r.hits.mask & cat.hits.mask
    assert both.sum() > 0.95 * max(r.hits.mask.sum(), cat.hits.mask.sum())
    assert np.abs(r.hits.depth[both] - cat.hits.depth[both]).max() < 0.05


# -- the command line, the matrix, the report and check -------------------------------------

def _isobench(env, *args, cwd=None):
    return subprocess.run([sys.executable, "-m", "isobench.bench.cli", *args], env=env,
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def test_cli_lists_renders_and_names_the_flag(demo_env, tmp_path):
    p = _isobench(demo_env, "methods")
    assert p.returncode == 0
    assert "sharp-trilinear" in p.stdout and "--sharpness" in p.stdout
    assert "keys6" in p.stdout and "overshoot 3.375" in p.stdout
    out = tmp_path / "k.png"
    p = _isobench(demo_env, "render", "torus", "--iso", "0.5", "--resample", "sharp-trilinear",
                  "--sharpness", "3", "--trace", "keys6", "--size", "48", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert out.exists() and out.with_suffix(".exr").exists()
    p = _isobench(demo_env, "render", "torus", "--iso", "0.5", "--resample", "sharp-trilinear",
                  "--sharpness", "-2", "-o", str(tmp_path / "bad.png"))
    assert p.returncode == 2
    assert p.stderr.strip() == "isobench: error: --sharpness: expected a positive number, " \
                               "got '-2'"
    p = _isobench(demo_env, "render", "torus", "--iso", "0.5", "--sharpness", "2",
                  "-o", str(tmp_path / "bad.png"))
    assert p.returncode == 2 and "--sharpness: not a parameter of 'catmull-rom'" in p.stderr
    assert not (tmp_path / "bad.png").exists()


DEMO_SCENE = """
[[scene]]
name = "demo-torus"
description = "the demo plugin's methods"
volume = "torus"
shape = [24, 24, 24]
size = [40, 40]
# with the paper's pair, whose ordering the gate must be able to test in every scene
methods = ["sharp-trilinear/keys6@sharpness=3", "catmull-rom/keys6", "sharp-trilinear/tricubic",
           "trilinear/trilinear", "catmull-rom/tricubic"]
ref_factor = 2
sweeps = false
[scene.camera]
rotate = [20, 30, 0]
frames = 2
"""


def test_matrix_report_and_check_with_the_plugin(demo_env, tmp_path):
    scene = tmp_path / "demo.toml"
    scene.write_text(DEMO_SCENE)
    out = tmp_path / "out"
    p = _isobench(demo_env, "run", str(scene), "-q", "-o", str(out),
                  "--cache-dir", str(tmp_path / "cache"))
    assert p.returncode == 0, p.stderr
    results = json.loads((out / "results.json").read_text())
    recs = {r["label"]: r for r in results["records"]}
    assert set(recs) == {"sharp-trilinear/keys6@sharpness=3", "catmull-rom/keys6",
                         "sharp-trilinear/tricubic", "trilinear/trilinear",
                         "catmull-rom/tricubic"}
    assert recs["sharp-trilinear/keys6@sharpness=3"]["params"]["sharpness"] == 3.0
    assert recs["sharp-trilinear/tricubic"]["params"]["sharpness"] == 2.0     # the default
    assert "keys6" in results["catalog"]["tracers"]
    assert results["catalog"]["resamplers"]["sharp-trilinear"]["params"] == {"sharpness": 2.0}
    for r in recs.values():
        assert r["metrics"]["coverage_fn"] is not None and r["metrics"]["coverage_fn"] < 0.2
    html = (out / "index.html").read_text()
    assert "keys6" in html and "sharp-trilinear" in html
    base = tmp_path / "base.json"
    p = _isobench(demo_env, "check", "--baseline", str(base), "--update", "--scenes",
                  str(scene), "-q", "--cache-dir", str(tmp_path / "cache"))
    assert p.returncode == 0, p.stderr
    p = _isobench(demo_env, "check", "--baseline", str(base), "--all", "-q")
    assert p.returncode == 0, p.stderr + p.stdout
    assert "sharp-trilinear/keys6@sharpness=3" in p.stdout and "catmull-rom/keys6" in p.stdout
