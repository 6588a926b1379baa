"""``isobench stress -o DIR``: the numerical-stability suite (:mod:`bench.stress`).

Writes ``DIR/stability.json`` (the document of :func:`bench.stress.run_stress`, schema
``"isobench.stability"``, NaN written as null) and ``DIR/stability.html`` (the self-contained
section of the report, :func:`reports.stability.render_stability`), and prints the summary, one line
per finding. DIR must not exist or be empty; both files are written into a temporary folder beside
it that is renamed to DIR at the end, so a failure leaves no partial output. The exit code is 0 when
the suite ran and every root solver handled every case it claims to handle
(:mod:`bench.stress.claims`; documented limits and the comparison solvers' wrong cubics are
findings, reported with ``note``), 1 when a solver failed a case it claims, 2 for bad input or an
unwritable output.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from isobench.bench.cli.render import output_dir

MIN_SIZE, MAX_SIZE = 8, 1024


def image_side(text: str) -> int:
    """An image side in pixels: an integer in MIN_SIZE..MAX_SIZE."""
    try:
        v = int(text)
    except ValueError:
        v = 0
    if not MIN_SIZE <= v <= MAX_SIZE:
        raise argparse.ArgumentTypeError(f"expected an integer in {MIN_SIZE}..{MAX_SIZE}, "
                                         f"got {text!r}")
    return v


def sections(text: str) -> tuple[str, ...]:
    """A comma-separated list of :data:`bench.stress.SECTIONS`."""
    from isobench.bench.stress.suite import SECTIONS

    parts = tuple(p.strip() for p in str(text).split(","))
    bad = [p for p in parts if p not in SECTIONS]
    if bad or not parts:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of "
                                         f"{', '.join(SECTIONS)}, got {text!r}")
    return tuple(dict.fromkeys(parts))


def _args(p) -> None:
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder (new or empty): stability.json and stability.html")
    p.add_argument("--quick", action="store_true",
                   help="a reduced suite (a quarter of the cubics, 8 scenes, 24 x 24 pixels)")
    p.add_argument("--size", type=image_side, default=None,
                   help=f"image side of the scenes and the precision renders, "
                        f"{MIN_SIZE}..{MAX_SIZE} (default 48 and 96; quick: 24 and 32)")
    p.add_argument("--sections", type=sections, default=None,
                   help="which sections to run: roots,scenes,precision,hardy (default all)")


def write_outputs(doc: dict, out: Path) -> None:
    """Write ``stability.json`` and ``stability.html`` of ``doc`` to the folder ``out`` (new or
    empty) through a temporary folder beside it, renamed at the end."""
    from isobench.bench.imageio import atomic_dir
    from isobench.reports.schema import json_safe
    from isobench.reports.stability import render_stability

    text = json.dumps(json_safe(doc), allow_nan=False, indent=1) + "\n"
    html = render_stability(doc)
    with atomic_dir(out) as tmp:
        (tmp / "stability.json").write_text(text, encoding="utf-8")
        (tmp / "stability.html").write_text(html, encoding="utf-8")


def run_stress_command(args) -> int:
    from isobench.bench.stress.suite import SECTIONS, run_stress

    out = output_dir(args.output)
    doc = run_stress(quick=args.quick, size=args.size, sections=args.sections or SECTIONS,
                     progress=lambda msg: print(f"stress: {msg}", flush=True))
    failures = apply_claims(doc)
    write_outputs(doc, out)
    for line in doc["summary"]["lines"]:
        mark = "ok  " if line["ok"] else ("FAIL" if line.get("claimed", True) else "note")
        print(f"{mark} {line['section']:<6} {line['item']:<28} {line['text']}")
    print(f"wrote {out / 'stability.json'} and {out / 'stability.html'} in "
          f"{doc['timings']['total_s']:.1f} s")
    if failures:
        print(f"stress: {failures} cubic(s) wrong that their solver claims to handle "
              f"(bench.stress.claims)", file=sys.stderr)
        return 1
    return 0


def apply_claims(doc: dict) -> int:
    """Mark each root solver's summary line by :mod:`bench.stress.claims` (``ok``: no failure
    of a claimed case; documented limits and unclaimed cases counted apart); returns the
    number of failures (the exit status is 1 when there is any)."""
    from isobench.bench.stress.claims import classify
    if not doc.get("roots"):
        return 0
    verdict = classify(doc["roots"])
    n = 0
    for line in doc["summary"]["lines"]:
        c = verdict.get(line["item"]) if line["section"] == "roots" else None
        if c is None:
            continue
        n += len(c["failures"])
        line["ok"] = not c["failures"] and not c["unclaimed"]
        line["claimed"] = not c["unclaimed"]
        parts = [f"{c['limits']} within documented limits"] if c["limits"] else []
        if c["unclaimed"]:
            parts.append(f"{c['unclaimed']} not claimed (a comparison solver)")
        if c["failures"]:
            parts.append(f"{len(c['failures'])} FAILURES of claimed cases: "
                         + "; ".join(c["failures"][:5]))
        if parts:
            line["text"] += " [" + ", ".join(parts) + "]"
    doc["summary"]["ok"] = all(x["ok"] for x in doc["summary"]["lines"])
    doc["summary"]["claim_failures"] = n
    return n


COMMANDS = [
    ("stress", "numerical stability at the extremes: root solvers against mpmath, corner-case "
     "scenes against the reference, float32 vs float64, Hardy's conditioning "
     "(stability.json, stability.html)", _args, run_stress_command),
]
