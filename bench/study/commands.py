"""The command line that reproduces one cell of the report: ``isobench score …`` for a
ray-cast or external method of a scene (its volume, isovalue, camera, image size, frames,
method, T factor, the resampler's parameters and the reference), ``isobench run …`` for the
mesh competitor, which ``score`` does not render.

The flags are those of :mod:`bench.cli.score` (``--rotate``, ``--zoom``, ``--size WxH``,
``--frames``, ``--step``, ``--axis``, ``--resample``/``--trace`` or ``--external``, ``--factor``,
one ``--NAME`` per resampler parameter, ``--ref-factor``, ``--reference``, ``--decimate``,
``--prefilter``, ``--solver``, ``--precision``, ``--no-skip``, ``--gradient``, ``--repeats``).
"""

from __future__ import annotations

import shlex

from isobench.bench.study.scenes import MethodSpec, Scene


def _num(v) -> str:
    return f"{float(v):g}"


def score_command(scene: Scene, method: MethodSpec) -> str:
    """The shell-quoted command that reproduces ``method`` on ``scene`` (module docstring)."""
    if method.kind == "mesh":
        return shlex.join(["isobench", "run", scene.name, "--size",
                           f"{scene.size[0]}x{scene.size[1]}", "--frames", str(scene.frames),
                           "-o", "out-run"]) + f"  # row {method.label}"
    argv = ["isobench", "score", scene.volume]
    if scene.iso is not None:     # in the volume's own units: --invert negates it again
        argv += ["--iso", _num(-scene.iso if scene.invert else scene.iso)]
    if scene.invert:
        argv.append("--invert")
    if scene.spacing is not None:
        argv += ["--spacing", ",".join(_num(x) for x in scene.spacing)]
    argv += ["--rotate", ",".join(_num(x) for x in scene.rotate), "--zoom", _num(scene.zoom),
             "--size", f"{scene.size[0]}x{scene.size[1]}", "--frames", str(scene.frames),
             "--step", _num(scene.step), "--axis", scene.axis]
    if method.kind == "external":
        argv += ["--external", shlex.join(method.command), "--external-name",
                 method.trace]
    else:
        argv += ["--resample", method.resample, "--trace", method.trace,
                 "--factor", _num(method.factor)]
        for name, value in method.params:
            argv += [f"--{name.replace('_', '-')}", _num(value)]
        argv += ["--solver", scene.solver, "--precision", scene.precision]
        if not scene.skip:
            argv.append("--no-skip")
        if method.gradient != "analytic":
            argv += ["--gradient", method.gradient]
    argv += ["--reference", scene.reference, "--ref-factor", str(scene.ref_factor)]
    if not scene.is_phantom:
        argv += ["--decimate", str(scene.decimate)]
    if scene.prefilter != "none":
        argv += ["--prefilter", scene.prefilter]
    argv += ["--repeats", str(scene.repeats)]
    return shlex.join(argv)
