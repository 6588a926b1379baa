"""Plugin registries: built-ins, unknown names, and a real third-party entry point."""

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
