"""Precision (bench/stress.py, section 3) and Hardy's conditioning (section 4).

Measured (isobench stress, sphere 41^3 and Marschner-Lobb 41^3, 96 x 96, view (30, 20, 10)):
float32 against float64 T moves no hit flag and changes depths by at most 2e-6 voxels for every
robust-solver method; robust32 against robust: at most 7e-8 voxels. The paper's Cardano solver
on Catmull-Rom T of the sphere (quadratic data, c3 ~ rounding) moves by up to 26 voxels (a
missed root, the ray hits the far side). Hardy: condition number 419 (R^2 = 1e-4) .. 5.4e3
(Franke's default 0.659) .. 9.7e14 (R^2 = 100, warned) .. 1.1e24 (R^2 = 1e6); T at S's own
vertices is off by 7e-4 of max |S| at R^2 = 100 and by 8 .. 66 times max |S| beyond, while T
stays finite; R^2 = 1e20 is singular in float64 and rejected.
"""

from __future__ import annotations

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.stress.hardy import hardy_suite
from isobench.bench.stress.precision import precision_suite
from isobench.methods.errors import InputError
from isobench.methods.resamplers.hardy import COND_WARN, hardy_inverse


@pytest.fixture(scope="module")
def precision():
    return precision_suite(("sphere",), size=32, shape=(25, 25, 25))["phantoms"][0]


@pytest.fixture(scope="module")
def hardy():
    return hardy_suite([1e-3, 0.1, 1.0, 10.0, 1e2, 1e4, 1e20], size=24)


def test_float32_t_changes_robust_images_by_rounding_only(precision):
    for label, d in precision["t_precision"].items():
        assert d["common"] > 0
        if "cardano" in label:
            continue                  # the baseline: recorded, not bounded (module docstring)
        assert d["mask_diff"] <= 1, label
        assert d["depth_diff_p95"] < 1e-5, label
        assert d["normal_diff_deg_max"] < 0.1, label


def test_float32_solvers_against_float64(precision):
    s = precision["solver_precision"]
    assert set(s) == {"catmull-rom/tricubic: robust32 vs robust",
                      "catmull-rom/tricubic: cardano32 vs cardano",
                      "hardy/tricubic: robust32 vs robust", "hardy/tricubic: cardano32 vs cardano"}
    for label in ("catmull-rom/tricubic: robust32 vs robust", "hardy/tricubic: robust32 vs robust"):
        assert s[label]["mask_diff"] <= 1 and s[label]["depth_diff_max"] < 1e-4


def test_hardy_condition_number_grows_with_r2(hardy):
    rows = [r for r in hardy["rows"] if r["cond"] is not None]
    conds = [r["cond"] for r in rows if r["r2"] >= 0.1]
    assert all(b > a for a, b in zip(conds, conds[1:]))
    assert any(r["default"] for r in rows)


def test_hardy_warns_exactly_when_ill_conditioned(hardy):
    for r in hardy["rows"]:
        if r["cond"] is not None:
            assert r["warned"] == (r["cond"] > COND_WARN) == r["should_warn"], r["r2"]


def test_hardy_results_are_finite_and_interpolate_while_well_conditioned(hardy):
    for r in hardy["rows"]:
        if r["cond"] is None:
            continue
        assert r["finite"], r["r2"]
        if r["cond"] < 1e10:
            assert r["site_error"] < 1e-9, r["r2"]
            assert r["pinholes"] == 0 and r["false_hits"] == 0


def test_hardy_singular_r2_is_rejected_not_a_crash(hardy):
    (row,) = [r for r in hardy["rows"] if r["r2"] == 1e20]
    assert row["cond"] is None and "singular" in row["error"] and "r2" in row["error"]
    with pytest.raises(InputError, match="r2"):
        hardy_inverse((1.0, 1.0, 1.0), 1e30)


def test_hardy_singular_r2_through_the_cli(tmp_path, capsys):
    rc = main(["render", "sphere", "--iso", "0", "--resample", "hardy", "--r2", "1e20",
               "--size", "16", "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "r2" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_default_r2_condition_by_spacing(hardy):
    c = hardy["default_r2_cond_by_spacing"]
    assert set(c) == {"1:1:1", "10:1:1", "1:1:10"}
    assert all(np.isfinite(v) for v in c.values())
