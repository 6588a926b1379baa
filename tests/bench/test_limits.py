"""bench.perf.limits: the count of computed T vertices it divides by, and the table it writes."""

import numpy as np

from isobench.bench.perf.limits import _within_reach, limits_table
from isobench.methods.render import resample
from isobench.methods.resamplers.shared import clamp_reach
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def test_within_reach_counts_the_vertices_the_resamplers_compute():
    rng = np.random.default_rng(0)
    vol = make_volume(rng.uniform(0, 1, (9, 10, 11)), (1.0, 1.0, 1.0))
    res = resample(vol, View(25, -15, 10), "trilinear", 1.5, background=-5.0)
    a = res.t_to_s
    nk, nj, ni = res.values.shape
    k, j, i = np.meshgrid(np.arange(nk), np.arange(nj), np.arange(ni), indexing="ij")
    s = np.einsum("rc,c...->r...", a[:3], np.stack([k, j, i, np.ones_like(k)]).astype(float))
    hi = np.array(vol.shape, float)[:, None, None, None] - 1
    reach = clamp_reach(a)[:, None, None, None]
    inside = np.all((s >= -reach) & (s <= hi + reach), axis=0)
    count = _within_reach(a, np.array(vol.shape, float), clamp_reach(a), nj, ni, nk)
    assert count == inside.sum()
    # and those are exactly the vertices that do not hold the background value
    assert count == (res.values != np.float32(-5.0)).sum()


def test_limits_table_rows():
    vol = make_volume(np.random.default_rng(1).uniform(0, 1, (16, 16, 16)), (1.0, 1.0, 1.0))
    rows = limits_table([vol], View(30, 20, 0), memory_bytes=2**26)
    kinds = [(r["kernel"], r["case"].split(":")[0]) for r in rows]
    assert ("catmull-rom", "arithmetic") in kinds and ("trilinear", "kernel") in kinds
    assert rows[-1]["kernel"] == "memory"
    for r in rows:
        assert r["ns_per_vertex"] > 0 and np.isclose(r["mvox_s"], 1e3 / r["ns_per_vertex"])
