"""``score`` and ``animate`` before their renders: a warm-up render that fails bad input at once,
and the reference mesh from the cache or built, said on stderr with its expected build time
(issue 16, items 1 and 7)."""

from __future__ import annotations

from pathlib import Path

from isobench.bench.cli.render import parse_spacing


def warm_up(args, vol, iso, view) -> None:
    """Check T's size for ``view`` and render an 8 x 8 image with the method before the
    reference is built: a method that cannot render (its parameters, its T) fails at once,
    and the kernels are loaded before any timed render (as ``run``'s tasks do)."""
    from isobench.methods.render import render
    from isobench.methods.tgrid import make_tgrid
    from isobench.methods.view import View
    make_tgrid(vol, view, args.factor, 4 if args.precision == "float32" else 8)
    render(vol, iso, View(view.yaw, view.pitch, view.roll, 8, 8, view.zoom), args.resample,
           args.trace, args.factor, args.solver, not args.no_skip, args.precision,
           gradient=args.gradient, **args.params)


def cached_reference(args, prog, vol, iso, kind, ref_factor, fld, full, d):
    """The reference mesh: from the cache (``--cache-dir``, default the user's; the key of
    :func:`bench.study.cache.reference_key`, shared with ``run``) or built, saying which and,
    for a build, about how long it takes (:func:`reference_estimate`)."""
    import time

    from isobench.bench.study.cache import Cache, reference_key, volume_identity_of
    from isobench.bench.study.tasks import reference_mesh
    from isobench.metrics.reference import reference_field
    path = None
    if not args.no_cache:
        from isobench.methods.defaults import user_cache_dir
        root = Path(args.cache_dir) if args.cache_dir else user_cache_dir() / "score"
        ident = volume_identity_of(args.volume, vol.shape, parse_spacing(args), d,
                                   args.prefilter, args.invert)
        path = Cache(root).reference_path(reference_key(ident, iso, kind, ref_factor))
    full_values = None if full is None else full.values
    name = Path(args.volume).name
    fine = int(vol.values.size) * ref_factor ** 3
    if path is not None and path.exists():
        text = f"reading the cached reference of {name} ({path})"
    else:
        est, source = reference_estimate(fine, f"{name}|{kind}")
        text = (f"building the reference of {name} ({kind}, {ref_factor}x finer grid of "
                f"{fine / 1e6:.1f} M voxels: ~{est:.0f} s, {source})")
    t0 = time.perf_counter()
    with prog.step(text):
        mesh, cached = reference_mesh(path, vol, iso, kind, ref_factor,
                                      lambda: reference_field(kind, vol, fld, full_values, d),
                                      full_values, d)
    if cached:
        prog.say(f"reused the cached reference of {name}: loaded in "
                 f"{time.perf_counter() - t0:.1f} s (built in {mesh.build_s:.1f} s)")
    else:
        remember_reference_rate(mesh.build_s / fine, f"{name}|{kind}")
        prog.say(f"built the reference of {name} in {mesh.build_s:.1f} s" +
                 (f"; cached in {path.parent}" if path is not None else ""))
    return mesh


#: The reference build's rate (seconds per voxel of its fine grid) remembered in the task
#: costs (:func:`bench.study.progress.costs_path`), per volume and reference kind (the rate
#: grows with the surface's area, so another volume's would mislead): ``PREFIX|NAME|KIND``.
REFERENCE_RATE_KEY = "reference|rate"


def reference_estimate(fine_voxels: int, volume: str) -> tuple[float, str]:
    """``(seconds, whence)``: the expected build time of the reference of ``volume``
    (``NAME|KIND``) over ``fine_voxels``, from the rate of its last build on this machine,
    else the prior rate (:data:`bench.study.progress.REFERENCE_S_PER_VOXEL`) stated as such."""
    from isobench.bench.study.progress import REFERENCE_S_PER_VOXEL, costs_path, read_costs
    rate = read_costs(costs_path()).get(f"{REFERENCE_RATE_KEY}|{volume}")
    if rate is not None and rate > 0:
        return rate * fine_voxels, "at the rate of its last build on this machine"
    return (REFERENCE_S_PER_VOXEL * fine_voxels,
            f"estimated at {REFERENCE_S_PER_VOXEL * 1e6:g} us per voxel")


def remember_reference_rate(rate: float, volume: str) -> None:
    from isobench.bench.study.progress import costs_path, write_costs
    write_costs(costs_path(), {f"{REFERENCE_RATE_KEY}|{volume}": float(rate)})
