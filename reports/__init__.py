"""isobench.reports: the results schema, the HTML report, baselines and the regression check
(DESIGN.md, "The house", floor 2). Imports nothing of isobench's but its own schema.

* :mod:`reports.schema`: ``SCHEMA_VERSION``, the field descriptions, ``validate(results)``;
* :mod:`reports.html`: ``render_report(results, assets, out_dir)``;
* :mod:`reports.figures`: the Pareto charts and colour bars (matplotlib, SVG);
* :mod:`reports.perf`: the performance section (``perf.json`` of ``python -m isobench.bench.perf``
in
  the output folder), its charts and floors;
* :mod:`reports.check`: the idiff-style comparison of a run with a baseline.
"""
