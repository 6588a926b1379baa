"""The proven interval of Hardy's resampler per S cell (methods.resamplers.hardy_bound) against
Hardy's own estimate (HardyField, resample_hardy) and against dense sampling of its weights."""

import numpy as np
import pytest

from isobench.methods.field import HardyField
from isobench.methods.render import resample
from isobench.methods.resamplers.hardy import default_r2, hardy_inverse, stencil_sites
from isobench.methods.resamplers.hardy_bound import (
    RTOL,
    asymmetry,
    cell_bounds,
    lebesgue_bounds,
    stencil_min_max,
)
from isobench.methods.view import View
from isobench.methods.volume import make_volume

CONFIGS = [((1.0, 1.0, 1.0), None), ((1.0, 1.0, 1.0), 0.25), ((1.0, 1.0, 1.0), 2.5),
           ((2.0, 1.0, 1.0), None), ((2.0, 1.0, 1.0), 0.25), ((2.0, 1.0, 1.0), 2.5)]
# the four configurations of the brief (issue 14) and the sampled prototype's numbers
PROTOTYPE = {((1.0, 1.0, 1.0), None): 2.83, ((1.0, 1.0, 1.0), 0.25): 2.45,
             ((1.0, 1.0, 1.0), 2.5): 3.10, ((2.0, 1.0, 1.0), None): 2.36}


def _sampled(ws, r2, n=41):
    """sum_i |w_i| and s = sum_i w_i on an n^3 lattice of the cell (fractions 0..1)."""
    r2 = default_r2(ws) if r2 is None else r2
    ainv = hardy_inverse(ws, r2)[0]
    sites = stencil_sites(ws)
    t = np.linspace(0.0, 1.0, n)
    frac = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
    p = frac * np.asarray(ws)
    phi = np.sqrt(((p[:, None, :] - sites[None]) ** 2).sum(-1) + r2)
    w = phi @ ainv
    return np.abs(w).sum(1), w.sum(1)


@pytest.mark.parametrize("ws, r2", CONFIGS)
def test_lebesgue_bounds_are_rigorous_and_tight_against_dense_sampling(ws, r2):
    lam, s_lo, s_hi = lebesgue_bounds(ws, r2)
    absw, s = _sampled(ws, r2)
    # rigour: never below what the weights reach on 41^3 points of the cell
    assert absw.max() <= lam
    assert s_lo <= s.min() <= s.max() <= s_hi
    # tightness: within 3 % of the sampled maximum (for s: of its distance from 1)
    assert lam <= 1.03 * absw.max()
    assert s_hi - 1.0 <= 1.03 * (s.max() - 1.0) + 1e-6
    assert 1.0 - s_lo <= 1.03 * (1.0 - s.min()) + 1e-6
    # the cell's corners are stencil sites: w_i = delta there, so s = 1 and Lambda >= 1
    assert s_lo <= 1.0 <= s_hi and lam >= 1.0
    if (ws, r2) in PROTOTYPE:
        assert lam <= 1.02 * PROTOTYPE[(ws, r2)]
        assert 0.990 * 0.98 <= s_lo and s_hi <= 1.016 * 1.02


# sup sum_i |w_i| and sup s over the cell, found by Nelder-Mead from the best of 11^3 starts
# (at the cell's centre, but for (2, 1, 1): at fractions (0.289, 1/2, 1/2) and its mirror);
# inf s = 1, at the corners
KNOWN = {((1.0, 1.0, 1.0), None): (2.8015213401069, 1.0035067927063),
         ((1.0, 1.0, 1.0), 0.25): (2.4281867420388, 1.0048203757354),
         ((1.0, 1.0, 1.0), 2.5): (3.0689345991639, 1.0014673702025),
         ((2.0, 1.0, 1.0), None): (2.3385388092741, 1.0057744903379)}


@pytest.mark.parametrize("ws, r2", list(KNOWN))
def test_known_answers(ws, r2):
    lam, s_lo, s_hi = lebesgue_bounds(ws, r2)
    lam_true, s_true = KNOWN[(ws, r2)]
    assert lam_true <= lam <= lam_true * (1 + RTOL) + 1e-6
    assert s_true <= s_hi <= 1 + (s_true - 1) * (1 + RTOL) + 1e-6
    assert 1.0 - 1e-6 <= s_lo <= 1.0


@pytest.mark.parametrize("ws, r2", [((1.0, 1.0, 1.0), None), ((2.0, 1.0, 1.0), 2.5)])
def test_half_cube_equals_full_cube(ws, r2):
    half = np.array(lebesgue_bounds(ws, r2))
    full = np.array(lebesgue_bounds(ws, r2, full=True))
    # both are within RTOL of the same extrema; the half cube's carries the stored inverse's
    # asymmetry (about cond(A) eps) on top
    assert asymmetry(ws, r2) < 1e-6
    np.testing.assert_allclose(half, full, rtol=RTOL, atol=1e-6)
    assert half[0] >= full[0] / (1 + RTOL)


def test_lebesgue_bounds_cached_and_defaults():
    assert lebesgue_bounds() is lebesgue_bounds((1, 1, 1), default_r2((1, 1, 1)))
    assert lebesgue_bounds((1, 1, 1), 0.25) is lebesgue_bounds((1.0, 1.0, 1.0), 0.25)


def _brute_min_max(values):
    nz, ny, nx = values.shape
    lo = np.empty((nz - 1, ny - 1, nx - 1))
    hi = np.empty_like(lo)
    for z in range(nz - 1):
        for y in range(ny - 1):
            for x in range(nx - 1):
                ids = [np.clip(np.arange(c - 1, c + 3), 0, n - 1)
                       for c, n in zip((z, y, x), values.shape)]
                st = values[np.ix_(*ids)]
                lo[z, y, x], hi[z, y, x] = st.min(), st.max()
    return lo, hi


@pytest.mark.parametrize("shape", [(2, 2, 2), (3, 5, 4), (7, 6, 9)])
def test_stencil_min_max_equals_brute_force_gather(shape):
    values = np.random.default_rng(3).normal(size=shape).astype(np.float32)
    lo, hi = stencil_min_max(values)
    blo, bhi = _brute_min_max(values.astype(np.float64))
    assert lo.shape == blo.shape == tuple(n - 1 for n in shape)
    np.testing.assert_array_equal(lo, blo)
    np.testing.assert_array_equal(hi, bhi)


def _volumes(shape, rng):
    z, y, x = np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij")
    smooth = 40.0 * np.sin(0.5 * x + 0.3 * y) * np.cos(0.4 * z) + 10.0
    yield "smooth", smooth
    yield "noisy", rng.uniform(-100.0, 100.0, shape)
    yield "offset-noise", 1000.0 + rng.normal(0.0, 1.0, shape)
    yield "steps", np.where(rng.random(shape) < 0.5, -3.0, 5.0)
    yield "constant", np.full(shape, 7.25)
    yield "negative-constant", np.full(shape, -3.5)


def _cell_points(cells, rng, n_random=150):
    """Fractions in each cell: random, corners, face centres, the centre (1 stays 1 - 1e-9, so
    the point belongs to this cell and not to the next one)."""
    g = np.array([0.0, 0.5, 1.0 - 1e-9])
    fixed = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    out = []
    for c in cells:
        frac = np.vstack([fixed, rng.random((n_random, 3)) * (1.0 - 1e-9)])
        out.append(c + frac)
    return np.array(out)                                          # (cells, points, 3) index


@pytest.mark.parametrize("ws, r2", CONFIGS)
def test_hardy_field_lies_within_its_cells_interval(ws, r2):
    rng = np.random.default_rng(11)
    shape = (7, 8, 9)
    for name, values in _volumes(shape, rng):
        vol = make_volume(values.astype(np.float32), ws)
        assert np.allclose(vol.world_scale, ws)
        lo, hi = cell_bounds(vol.values, ws, r2)
        assert lo.dtype == hi.dtype == np.float32
        assert lo.shape == tuple(n - 1 for n in shape)
        # every cell of a border layer and random interior ones
        cells = [np.array(c) for c in np.ndindex(*lo.shape)
                 if 0 in c or any(c[a] == lo.shape[a] - 1 for a in range(3))]
        cells = [cells[i] for i in rng.choice(len(cells), 16, replace=False)]
        cells += [rng.integers(0, lo.shape) for _ in range(8)]
        idx = _cell_points(cells, rng)
        f = HardyField(vol, r2).value(idx.reshape(-1, 3) * np.asarray(ws)).reshape(idx.shape[:2])
        for c, fc in zip(cells, f):
            c = tuple(c)
            assert (lo[c] <= fc).all() and (fc <= hi[c]).all(), (name, c, lo[c], hi[c],
                                                                 fc.min(), fc.max())
        if name.endswith("constant"):
            lam, s_lo, s_hi = lebesgue_bounds(ws, r2)
            k = float(values.flat[0])
            want = sorted((k * s_lo, k * s_hi))
            np.testing.assert_allclose(lo, want[0], rtol=1e-5)
            np.testing.assert_allclose(hi, want[1], rtol=1e-5)


def test_interval_is_the_formula_rounded_outward():
    rng = np.random.default_rng(5)
    values = rng.normal(3.0, 2.0, (5, 6, 7)).astype(np.float32)
    lam, s_lo, s_hi = lebesgue_bounds()
    lo, hi = cell_bounds(values)
    vmin, vmax = stencil_min_max(values)
    c, r = (vmax + vmin) / 2, (vmax - vmin) / 2
    exact_lo = np.minimum(c * s_lo, c * s_hi) - r * lam
    exact_hi = np.maximum(c * s_lo, c * s_hi) + r * lam
    assert (lo <= exact_lo).all() and (hi >= exact_hi).all()
    scale = np.maximum(np.abs(exact_lo), np.abs(exact_hi))
    assert (exact_lo - lo <= 2e-6 * scale + 1e-30).all()
    assert (hi - exact_hi <= 2e-6 * scale + 1e-30).all()


@pytest.mark.parametrize("spacing, r2", [((1.0, 1.0, 1.0), None), ((2.0, 1.0, 1.0), 2.5)])
def test_resampled_t_lies_within_its_s_cells_interval(spacing, r2):
    rng = np.random.default_rng(2)
    shape = (8, 9, 10)
    vol = make_volume(rng.uniform(-50.0, 80.0, shape).astype(np.float32), spacing)
    ws = tuple(float(x) for x in vol.world_scale)
    params = {} if r2 is None else {"r2": r2}
    res = resample(vol, View(31, -12, 7), "hardy", 1.6, "float32", **params)
    lo, hi = cell_bounds(vol.values, ws, r2)
    kji = np.stack(np.meshgrid(*[np.arange(n) for n in res.values.shape], indexing="ij"),
                   -1).reshape(-1, 3)
    s = (res.t_to_s @ np.c_[kji, np.ones(len(kji))].T).T[:, :3]
    n = np.array(shape)
    inside = np.all((s >= 0) & (s <= n - 1), axis=1)
    assert inside.sum() > 1000
    s, kji = s[inside], kji[inside]
    c = np.minimum(np.floor(s).astype(int), n - 2)
    t = res.values[tuple(kji.T)]
    cl, ch = lo[tuple(c.T)], hi[tuple(c.T)]
    assert ((cl <= t) & (t <= ch)).all()


@pytest.mark.parametrize("ws, r2", [((1.0, 1.0, 1.0), None), ((1.0, 1.0, 1.0), 2.5),
                                    ((2.0, 1.0, 1.0), 0.25)])
@pytest.mark.parametrize("half_width", [0.25, 0.1, 0.03, 0.005])
def test_each_boxs_bound_holds_on_samples_of_the_box(ws, r2, half_width):
    # the Taylor models themselves (first and second order, with their remainders), box by
    # box, for sum |w_i| and for +-s: not only the search's final answer
    from isobench.methods.resamplers.hardy_bound import _Objective
    rng = np.random.default_rng(int(half_width * 1000))
    r2 = default_r2(ws) if r2 is None else r2
    ainv = hardy_inverse(ws, r2)[0]
    sites = stencil_sites(ws)
    w = np.asarray(ws)
    k = ainv.sum(1)
    objs = [_Objective(ainv, sites, r2), _Objective(ainv, sites, r2, k, 1.0),
            _Objective(ainv, sites, r2, -k, -1.0)]
    centres = rng.uniform(half_width, 1.0 - half_width, (40, 3))
    g = np.linspace(-1.0, 1.0, 7)
    offs = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pts = (centres[:, None, :] + half_width * offs[None]) * w          # (40, 343, 3)
    for obj in objs:
        val, ub, corner = obj.boxes(centres * w, half_width * w)
        sampled = obj.value(pts.reshape(-1, 3)).reshape(pts.shape[:2]).max(1)
        assert (sampled <= ub + 1e-9).all()
        assert np.allclose(val, obj.value(centres * w))
        assert (obj.value(corner) <= ub + 1e-9).all()


def test_third_derivative_bound_of_the_multiquadric():
    # |d^3/dt^3 sqrt(|x + t u|^2 + R^2)| <= 2 / (sqrt(3) phi^2), attained where u.x = phi/sqrt3
    rng = np.random.default_rng(0)
    for _ in range(200):
        r2 = rng.uniform(0.05, 3.0)
        x = rng.normal(size=3) * rng.uniform(0.0, 4.0)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        b = x @ u
        phi2 = x @ x + r2
        c = phi2 - b * b
        exact = 3.0 * c * abs(b) / phi2 ** 2.5            # f''' at t = 0
        h = 1e-3
        f = [np.sqrt((x + (j * h) * u) @ (x + (j * h) * u) + r2) for j in (-2, -1, 1, 2)]
        fd = (f[3] - 2 * f[2] + 2 * f[1] - f[0]) / (2 * h ** 3)
        assert abs(abs(fd) - exact) <= 1e-3 * (1 + exact)
        assert exact <= 2.0 / (np.sqrt(3.0) * phi2) * (1 + 1e-12)


def test_invalid_r2_is_an_input_error():
    from isobench.methods.errors import InputError
    with pytest.raises(InputError):
        lebesgue_bounds((1, 1, 1), -1.0)
    with pytest.raises(InputError):
        cell_bounds(np.zeros((3, 3, 3), np.float32), (1, 1, 1), 0.0)


@pytest.mark.parametrize("r2", [0.25, 2.5])
def test_single_weight_needs_and_gets_its_third_order_remainder(r2):
    # one weight w_i = sum_m ainv[m, i] phi_m on boxes of half-width 1/4: the quadratic model
    # alone is exceeded on some box (so the remainder matters), the bound with it is not
    from isobench.methods.resamplers.hardy_bound import _geometry, _Objective, _phi, _second_order
    ws = (1.0, 1.0, 1.0)
    ainv = hardy_inverse(ws, r2)[0]
    sites = stencil_sites(ws)
    rng = np.random.default_rng(4)
    hw = 0.25
    c = rng.uniform(hw, 1 - hw, (60, 3))
    d = np.full(3, hw)
    g = np.linspace(-1.0, 1.0, 9)
    offs = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pts = (c[:, None, :] + hw * offs[None]).reshape(-1, 3)
    phi, gphi, h, hess = _geometry(c, d, sites, r2)
    rho = 0.5 * float(d @ d)
    exceeded = False
    for i in (0, 5, 21, 42):
        k = ainv[:, i]
        val = phi @ k
        grad = np.stack([x @ k for x in gphi], axis=1)
        hk = {ab: x @ k for ab, x in hess.items()}
        true = (_phi(pts, sites, r2) @ k).reshape(len(c), -1).max(1)
        quad_only = _second_order(val, grad, hk, np.zeros(len(c)), d, rho)
        exceeded |= bool((true > quad_only).any())
        assert (true <= _second_order(val, grad, hk, (h * h) @ np.abs(k), d, rho)).all()
        assert (true <= _Objective(ainv, sites, r2, k, 0.0).boxes(c, d)[1]).all()
    assert exceeded
