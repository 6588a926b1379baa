"""reports.schema: validate() on a real run and on broken copies; json_safe; the CSV row."""

import copy
import json
import math

import pytest

from isobench.reports.schema import (
    CSV_COLUMNS,
    METRIC_KEYS,
    SCHEMA_VERSION,
    SchemaError,
    csv_row,
    json_safe,
    validate,
)


def test_real_results_validate(tiny):
    res = tiny["results"]
    assert validate(res) is res
    assert res["schema_version"] == SCHEMA_VERSION
    assert len(csv_row(res["records"][0])) == len(CSV_COLUMNS)


def _broken(res, path, value=None, delete=False):
    doc = copy.deepcopy(res)
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    if delete:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


@pytest.mark.parametrize("path, value, delete, needle", [
    (("schema_version",), 99, False, "schema_version"),
    (("records", 0, "metrics", "flicker"), math.nan, False, "records[0].metrics.flicker"),
    (("records", 0, "metrics", "flicker"), "1.0", False, "records[0].metrics.flicker"),
    (("records", 0, "metrics", "sobel_energy"), None, True, "missing key(s) sobel_energy"),
    (("records", 0, "metrics", "speed"), 1.0, False, "unknown key(s) speed"),
    (("records", 0, "timings", "total_s"), None, True, "total_s"),
    (("records", 0, "kind"), "voxels", False, "records[0].kind"),
    (("records", 0, "series"), [], False, "records[0].series"),
    (("records", 0, "label"), "nope/nope", False, "not among scene"),
    (("records", 0, "scene"), "elsewhere", False, "not in results.scenes"),
    (("generated",), "yesterday", False, "generated"),
    (("environment", "packages"), None, True, "packages"),
    (("scenes", 0, "size"), [48], False, "scenes[0].size"),
    # timings without their spread, or a spread that does not describe its samples
    (("records", 0, "timings", "spread"), None, True, "missing key(s) spread"),
    (("records", 0, "timings", "spread", "trace_s"), None, True, "missing key(s) trace_s"),
    (("records", 0, "timings", "spread", "total_s", "min"), None, True, "missing key(s) min"),
    (("records", 0, "timings", "spread", "total_s", "samples"), [0.1], False,
     "timings.spread.total_s.samples"),
    (("records", 0, "timings", "spread", "trace_s", "max"), 1e9, False,
     "timings.spread.trace_s.max"),
    (("records", 0, "timings", "total_s"), 123.0, False, "timings.total_s"),
    (("records", 0, "timings", "repeats"), 0, False, "timings.repeats"),
    (("run", "load"), None, True, "run.load"),
    (("run", "load", "loadavg_end"), [1.0], False, "run.load.loadavg_end"),
])
def test_broken_results_are_rejected_with_their_location(tiny, path, value, delete, needle):
    with pytest.raises(SchemaError) as exc:
        validate(_broken(tiny["results"], path, value, delete))
    assert needle in str(exc.value)


def test_duplicate_records_are_rejected(tiny):
    doc = copy.deepcopy(tiny["results"])
    doc["records"].append(copy.deepcopy(doc["records"][0]))
    with pytest.raises(SchemaError, match="duplicate record"):
        validate(doc)


def test_json_safe_writes_null_for_nan():
    doc = json_safe({"a": math.nan, "b": [1.0, math.inf, (2, -math.inf)], "c": "x"})
    assert doc == {"a": None, "b": [1.0, None, [2, None]], "c": "x"}
    json.dumps(doc, allow_nan=False)


def test_every_metric_documented():
    from isobench.bench.study.scoring import METRIC_KEYS as SCORED
    assert tuple(SCORED) == METRIC_KEYS


def test_timings_carry_their_samples(tiny):
    """3 frames x the default 3 repeats per stage; build_s one sample per repeat."""
    from isobench.reports.schema import SPREAD_STAGES
    for rec in tiny["results"]["records"]:
        t = rec["timings"]
        assert t["repeats"] == 3 and set(t["spread"]) == set(SPREAD_STAGES)
        for k in SPREAD_STAGES:
            n = 3 if k == "build_s" else rec["frames"] * 3
            assert len(t["spread"][k]["samples"]) == n
            assert t["spread"][k]["min"] <= t[k] <= t["spread"][k]["max"]
