"""The performance section of the HTML report, from the JSON of ``python -m isobench.bench.perf``.

The benchmark (``bench/perf.py``) and the method matrix (``isobench run``) are separate
commands; the report joins them through a file. :func:`perf_section` looks for
``perf.json`` (:data:`PERF_FILE`) in the report's output folder, and
:func:`reports.html.render_report` shows the section when it is there. So either::

    python -m isobench.bench.perf -o out/perf.json      # first the benchmark ...
    isobench run SCENES -o out                 # ... then the run, whose report includes it

or the reverse order followed by a second ``isobench run -o out`` (cheap: its records come
from the cache). Without ``perf.json`` the report has no performance section. A ``perf.json``
that cannot be read or is not a benchmark document does not stop the report: the section is
replaced by a note that names the file and what is wrong with it.

The document (plain JSON, as ``bench.perf.main`` writes it; ``NaN`` is accepted and read as null)
has the keys:

* ``environment``: the machine (``processor``, ``machine``, ``cpus``, ``numba_threads``) and
  package versions (``python``, ``numpy``, ``numba``, ``scipy``, ``vtk``);
* ``resampling``: rows ``{S, T, method, seconds, mvox_s}``, output Mvox/s of each resampler
  and of its peers (scipy ``affine_transform``, VTK ``vtkImageReslice``); rows whose method
  starts with ``"ratio "`` (``"ratio catmull-rom / vtk cubic"``) hold a throughput ratio in
  ``mvox_s`` and null ``seconds``;
* ``frames``: rows ``{S, size, method, single_ms, per_frame_ms, build_ms, peak_mb}`` (and
  ``triangles`` for the mesh rows ``"mesh: ..."``, optional ``first_ms``: the
  combination's first frame in the process): one frame, and the mean per frame of an
  animation, of each resampler/tracer against the mesh pipeline;
* ``limits`` (optional): rows ``{kernel, case, ns_per_vertex, mvox_s}`` of
  :mod:`bench.perf.limits`, the resampling kernels against their limits;
* ``scaling``: rows ``{threads, S, size, resample_s, bounds_s, trace_s, shade_s, total_s}`` of
  catmull-rom/tricubic frames; the values are **milliseconds** despite the ``_s`` names (the
  render's stage keys, multiplied by 1000);
* ``sparse``: rows ``{volume, mode, resample_ms, bounds_ms, trace_ms, total_ms,
  effective_mvox_s, maxrss_mb, pixels_hit}``, ``mode`` ``"dense"`` or ``"sparse"``.

The section shows four charts (:func:`perf_figures`, matplotlib SVG in ``figures/``), the
numbers as sortable tables, the machine, and the performance floors of the project
(:func:`floors`), each computed from the data and stated as met, not met or not measured:

* catmull-rom resampling at least :data:`FLOOR_CUBIC` times VTK cubic's throughput and
  trilinear at least :data:`FLOOR_LINEAR` times VTK linear's (the ratio rows, per S size);
* one catmull-rom/tricubic frame of the largest S measured at :data:`FLOOR_FRAME_SIZE` squared
  (1024²) pixels faster than the plain mesh pipeline's (``"mesh: skimage marching_cubes +
  embree"``: scikit-image's marching cubes of S with its own normals, Embree build and one
  trace), ``single_ms`` against ``single_ms``.

The package, by job: :mod:`.document` reads and checks the document, :mod:`.floor_status` evaluates
the floors, :mod:`.charts` draws the charts, :mod:`.tables` lays out the tables and the machine
line, :mod:`.section` joins them into the template data (:func:`perf_section`); :mod:`.text`
reads and writes S sizes, ratios and milliseconds for all of them.
"""

from isobench.reports.perf.charts import perf_figures
from isobench.reports.perf.document import PERF_FILE, SECTIONS, check_perf, load_perf
from isobench.reports.perf.floor_status import (
    FLOOR_CUBIC,
    FLOOR_FRAME_SIZE,
    FLOOR_LINEAR,
    FRAME_METHOD,
    MESH_METHOD,
    RATIO_FLOORS,
    floors,
)
from isobench.reports.perf.section import perf_section

__all__ = ["FLOOR_CUBIC", "FLOOR_FRAME_SIZE", "FLOOR_LINEAR", "FRAME_METHOD", "MESH_METHOD",
           "PERF_FILE", "RATIO_FLOORS", "SECTIONS", "check_perf", "floors", "load_perf",
           "perf_figures", "perf_section"]
