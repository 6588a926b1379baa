"""Reading and checking the benchmark document ``perf.json`` (the keys and row fields are listed
in :mod:`reports.perf`)."""

from __future__ import annotations

import json
from pathlib import Path

from isobench.reports.perf.text import voxels
from isobench.reports.schema import json_safe

PERF_FILE = "perf.json"

_STR, _INT, _NUM = "string", "integer", "number"
SECTIONS = {
    "resampling": {"S": _STR, "T": _STR, "method": _STR, "seconds": _NUM, "mvox_s": _NUM},
    "frames": {"S": _STR, "size": _INT, "method": _STR, "single_ms": _NUM,
               "per_frame_ms": _NUM, "build_ms": _NUM, "peak_mb": _NUM},
    "scaling": {"threads": _INT, "S": _STR, "size": _INT, "resample_s": _NUM,
                "bounds_s": _NUM, "trace_s": _NUM, "shade_s": _NUM, "total_s": _NUM},
    "sparse": {"volume": _STR, "mode": _STR, "resample_ms": _NUM, "bounds_ms": _NUM,
               "trace_ms": _NUM, "total_ms": _NUM, "effective_mvox_s": _NUM,
               "maxrss_mb": _NUM, "pixels_hit": _INT},
}


def load_perf(path) -> dict:
    """The benchmark document in the file ``path``, checked (:func:`check_perf`); a file that
    cannot be read, is not JSON or is not a benchmark document raises one ``ValueError`` that
    names the file and what was expected."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc}); expected the output of "
                         "python -m isobench.bench.perf -o PATH") from None
    return check_perf(doc, name=str(path))


def check_perf(doc, name: str = PERF_FILE) -> dict:
    """``doc`` with non-finite numbers as None, after checking that it is a benchmark document
    (:mod:`reports.perf`): an ``environment`` object and the four row lists (each may be empty),
    every row with its fields of the right type (numbers may be null; extra fields are kept).
    Raises ``ValueError`` naming the first offending field and what was expected."""
    if not isinstance(doc, dict):
        raise ValueError(f"{name}: expected a JSON object with the keys environment, "
                         f"{', '.join(SECTIONS)} (python -m isobench.bench.perf), "
                         f"got {type(doc).__name__}")
    missing = [k for k in ("environment", *SECTIONS) if k not in doc]
    if missing:
        raise ValueError(f"{name}: missing {', '.join(missing)}; expected the keys "
                         f"environment, {', '.join(SECTIONS)} (python -m isobench.bench.perf)")
    doc = json_safe(doc)
    if not isinstance(doc["environment"], dict):
        raise ValueError(f"{name}: environment: expected an object, "
                         f"got {type(doc['environment']).__name__}")
    for section, fields in SECTIONS.items():
        rows = doc[section]
        if not isinstance(rows, list):
            raise ValueError(f"{name}: {section}: expected a list of rows, "
                             f"got {type(rows).__name__}")
        for i, row in enumerate(rows):
            where = f"{name}: {section}[{i}]"
            if not isinstance(row, dict):
                raise ValueError(f"{where}: expected an object, got {type(row).__name__}")
            for key, kind in fields.items():
                if key not in row:
                    raise ValueError(f"{where}: missing {key!r}")
                v = row[key]
                ok = (isinstance(v, str) if kind == _STR else
                      isinstance(v, int) and not isinstance(v, bool) if kind == _INT else
                      v is None or isinstance(v, (int, float)) and not isinstance(v, bool))
                if not ok:
                    raise ValueError(f"{where}.{key}: expected {'a ' if kind != _INT else 'an '}"
                                     f"{kind}{' or null' if kind == _NUM else ''}, got {v!r}")
            if "S" in fields and voxels(row["S"]) is None:
                raise ValueError(f"{where}.S: expected a size like '64^3', got {row['S']!r}")
            if section == "sparse" and row["mode"] not in ("dense", "sparse"):
                raise ValueError(f"{where}.mode: expected 'dense' or 'sparse', "
                                 f"got {row['mode']!r}")
    return doc
