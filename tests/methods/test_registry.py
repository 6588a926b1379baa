"""Plugin registries: built-ins, unknown names, and a real third-party entry point."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.render import render
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def test_builtins_registered():
    assert set(registry.RESAMPLERS) >= {"trilinear", "catmull-rom", "hardy"}
    assert set(registry.TRACERS) >= {"trilinear", "tricubic"}


def test_unknown_names_list_valid_ones():
    with pytest.raises(InputError, match="catmull-rom"):
        registry.get_resampler("bicubic")
    with pytest.raises(InputError, match="tricubic"):
        registry.get_tracer("quintic")


def test_third_party_resampler_through_entry_point(tmp_path, monkeypatch):
    # A real installed distribution (a .dist-info on sys.path) with an isobench.resamplers
    # entry point: the plugin is one module plus one registration line.
    (tmp_path / "nearest_plugin.py").write_text(textwrap.dedent('''
        import numpy as np
        from isobench.methods.registry import ResamplerSpec

        def resample_nearest(values, t_to_s, shape, background, dtype, world_scale):
            k, j, i = np.indices(shape)
            s = np.tensordot(t_to_s[:3, :3], np.stack([k, j, i]), 1)
            s = s + t_to_s[:3, 3, None, None, None]
            idx = np.rint(s).astype(int)
            inside = np.all([(idx[a] >= 0) & (idx[a] < values.shape[a]) for a in range(3)], 0)
            out = np.full(shape, values.min() if background is None else background, dtype)
            out[inside] = values[tuple(idx[a][inside] for a in range(3))]
            return out

        SPEC = ResamplerSpec("nearest", resample_nearest, "nearest neighbour", "test plugin")
    '''))
    dist = tmp_path / "nearest_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: nearest-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[isobench.resamplers]\nnearest = nearest_plugin:SPEC\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_LOADED_ENTRY_POINTS", False)
    try:
        spec = registry.get_resampler("nearest")
        assert spec.description == "nearest neighbour"
        z = np.arange(9.0)[:, None, None] * np.ones((9, 9, 9))
        r = render(make_volume(z), 4.0, View(0, 0, 0, 8, 8), "nearest", "trilinear", factor=1)
        assert r.hits.mask[2:6, 2:6].all()
    finally:
        registry.RESAMPLERS.pop("nearest", None)
        sys.modules.pop("nearest_plugin", None)


# -- specs carry what the rest needs ---------------------------------------------------------

def _entry_point_dist(tmp_path, module: str, source: str, group: str, line: str):
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(source))
    dist = tmp_path / f"{module}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{group}]\n{line}\n")


def test_plugin_reusing_a_builtin_name_is_refused_with_one_line(tmp_path, monkeypatch):
    _entry_point_dist(tmp_path, "dup_plugin", '''
        from isobench.methods.registry import ResamplerSpec
        SPEC = ResamplerSpec("trilinear", "dup_plugin:nothing", "an impostor", "test")
    ''', "isobench.resamplers", "trilinear = dup_plugin:SPEC")
    builtin = registry.RESAMPLERS["trilinear"]
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_LOADED_ENTRY_POINTS", False)
    try:
        with pytest.warns(registry.PluginWarning, match="refused ResamplerSpec 'trilinear'"):
            registry.load_entry_points()
        assert registry.get_resampler("trilinear") is builtin
    finally:
        sys.modules.pop("dup_plugin", None)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    p = subprocess.run([sys.executable, "-m", "isobench.bench.cli", "methods"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "an impostor" not in p.stdout
    lines = [ln for ln in p.stderr.splitlines() if "dup_plugin" in ln]
    assert len(lines) == 1 and lines[0].startswith("isobench: warning: plugin dup_plugin")


def test_a_broken_or_reserved_plugin_is_skipped_with_one_line(tmp_path, monkeypatch):
    _entry_point_dist(tmp_path, "broken_plugin", 'raise ImportError("no such numerics")\n',
                      "isobench.tracers", "broken = broken_plugin:SPEC")
    _entry_point_dist(tmp_path, "reserved_plugin", (
        "from isobench.methods.registry import Param, ResamplerSpec\n"
        "SPEC = ResamplerSpec('reserved', 'reserved_plugin:f', 'x', 'test',\n"
        "                     (Param('factor', 1),))\n"),
        "isobench.resamplers", "reserved = reserved_plugin:SPEC")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_LOADED_ENTRY_POINTS", False)
    try:
        with pytest.warns(registry.PluginWarning) as record:
            registry.load_entry_points()
        text = [str(w.message) for w in record]
        assert any("'broken' in isobench.tracers: not loaded (ImportError: no such numerics)"
                   in t for t in text)
        assert any("refused ResamplerSpec 'reserved': parameter 'factor' is reserved" in t
                   for t in text)
        assert "broken" not in registry.TRACERS and "reserved" not in registry.RESAMPLERS
    finally:
        sys.modules.pop("broken_plugin", None)
        sys.modules.pop("reserved_plugin", None)


def test_every_solver_list_is_the_registry():
    from isobench.bench.cli.main import build_parser
    from isobench.bench.study.scenes import scene_from_dict
    names = registry.solver_names()
    assert set(names) >= {"robust", "cardano", "robust32", "cardano32"}
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for cmd in ("render", "score", "run"):
        solver = next(a for a in sub.choices[cmd]._actions if a.dest == "solver")
        assert tuple(solver.choices) == names
    assert scene_from_dict({"volume": "sphere", "solver": "cardano32",
                            "methods": ["trilinear/trilinear"]}).solver == "cardano32"
    out = np.empty(3)
    for name in names:                       # each resolves to a kernel with the contract
        n = registry.resolve(registry.get_solver(name).function)(
            -0.09375, 0.6875, -1.5, 1.0, 0.0, 1.0, out)   # (t-1/4)(t-1/2)(t-3/4)
        np.testing.assert_allclose(out[:n], [0.25, 0.5, 0.75], atol=1e-5)


def test_the_caster_compiles_the_solver_the_registry_names():
    spec = registry.SolverSpec("robust-again", "isobench.methods.casting.roots:robust_in",
                               "the robust solver under another name")
    registry.register_solver(spec)
    try:
        z = np.arange(9.0)[:, None, None] * np.ones((9, 9, 9))
        vol = make_volume(np.sin(z) + z / 3)
        a = render(vol, 1.5, View(20, 30, 0, 24, 24), solver="robust-again")
        b = render(vol, 1.5, View(20, 30, 0, 24, 24), solver="robust")
        assert a.hits.mask.sum() > 50 and np.array_equal(a.rgb, b.rgb)
        with pytest.raises(InputError, match="solver 'nope': unknown; expected one of"):
            render(vol, 1.5, View(20, 30, 0, 24, 24), solver="nope")
    finally:
        registry.SOLVERS.pop("robust-again")


def test_a_tracer_without_a_bound_falls_back_to_dense_and_says_so():
    spec = registry.TracerSpec("tricubic-unbounded", "isobench.methods.tracers.tricubic",
                               "tricubic without its overshoot factor", "test")
    registry.register_tracer(spec)
    try:
        vol = make_volume(np.fromfunction(lambda z, y, x: (z - 5) ** 2 + (y - 5) ** 2
                                          + (x - 5) ** 2, (11, 11, 11)))
        with pytest.warns(registry.PluginWarning, match="tracer 'tricubic-unbounded' declares "
                                                        "no overshoot factor"):
            r = render(vol, 12.0, View(10, 20, 0, 32, 32), trace="tricubic-unbounded")
        assert r.hits.stats["sparse"].startswith("sparse T off: tracer")
        dense = render(vol, 12.0, View(10, 20, 0, 32, 32), trace="tricubic", sparse=False)
        assert r.hits.mask.sum() > 100 and np.array_equal(r.rgb, dense.rgb)
    finally:
        registry.TRACERS.pop("tricubic-unbounded")


def test_params_resolve_through_the_spec():
    from isobench.methods.resamplers.hardy import default_r2
    hardy = registry.get_resampler("hardy")
    ws = (1.0, 2.0, 0.5)
    assert hardy.resolve_params({}, ws) == {"r2": default_r2(ws)}
    assert hardy.resolve_params({"r2": "2.5"}, ws) == {"r2": 2.5}
    assert registry.get_resampler("trilinear").resolve_params({}) == {}
    for bad, msg in ((0, "r2: expected a positive number"), (True, "r2: expected"),
                     ("x", "r2: expected a positive number")):
        with pytest.raises(InputError, match=msg):
            hardy.check_params({"r2": bad})
    with pytest.raises(InputError, match="^sigma: not a parameter of 'hardy'; expected one "
                                         "of r2$"):
        hardy.check_params({"sigma": 1})


def test_code_version_includes_plugin_sources(tmp_path, monkeypatch):
    from isobench.bench.study import cache
    mod = tmp_path / "edited_plugin.py"
    mod.write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "PLUGIN_MODULES", registry.PLUGIN_MODULES | {"edited_plugin"})
    cache.code_version.cache_clear()
    try:
        assert mod.resolve() in [p.resolve() for p in cache.plugin_sources()]
        before = cache.code_version()
        mod.write_text("X = 2\n")
        cache.code_version.cache_clear()
        assert cache.code_version() != before
    finally:
        cache.code_version.cache_clear()


# -- the command line: parameters become flags, fast start-up ---------------------------------

def test_flag_message_maps_leading_parameter_names():
    from isobench.bench.cli.main import flag_message
    flags = {"--iso", "--size", "--factor", "--r2", "--ref-factor"}
    assert flag_message("iso: expected a number", flags) == "--iso: expected a number"
    assert flag_message("factor, size: too big", flags) == "--factor, --size: too big"
    assert flag_message("ref_factor: at most 8", flags) == "--ref-factor: at most 8"
    assert flag_message("zoom: expected", flags) == "zoom: expected"      # no such flag
    assert flag_message("scene 'x': unknown", flags) == "scene 'x': unknown"


def test_cli_maps_numerics_errors_to_flags(capsys):
    from isobench.bench.cli.main import main
    assert main(["render", "sphere", "--iso", "0", "--resample", "hardy", "--r2", "0",
                 "-o", "x.png"]) == 2
    assert capsys.readouterr().err.strip() == ("isobench: error: --r2: expected a positive "
                                               "number, got '0'")
    assert main(["render", "sphere", "--iso", "0", "--r2", "1", "-o", "x.png"]) == 2
    assert "--r2: not a parameter of 'catmull-rom'" in capsys.readouterr().err
    assert main(["render", "sphere", "--iso", "0", "--rotate", "1,2", "-o", "x.png"]) == 2
    assert capsys.readouterr().err.startswith("isobench: error: --rotate: expected three")


def test_the_cli_imports_no_heavy_library_before_parsing():
    code = ("import sys\nfrom isobench.bench.cli.main import build_parser\n"
            "build_parser().parse_args(['methods'])\n"
            "print(' '.join(m for m in ('numpy', 'numba', 'matplotlib', 'colour', 'scipy', "
            "'OpenImageIO', 'embreex', 'skimage') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == ""
