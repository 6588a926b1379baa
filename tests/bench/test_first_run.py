"""The command line is never silent about the first run's JIT: a rendering command says that it
compiles the kernels when the kernel cache holds none (bench.cli.main.first_run_notice)."""

import io

from isobench.bench.cli.main import first_run_notice


def test_first_run_is_announced_once_the_cache_is_empty(tmp_path, monkeypatch):
    monkeypatch.setenv("ISOBENCH_KERNEL_CACHE", str(tmp_path))
    out = io.StringIO()
    assert first_run_notice("render", out) and "compiling the numba kernels" in out.getvalue()
    assert not first_run_notice("methods", io.StringIO())          # renders nothing
    (tmp_path / "kernels" / "isobench_cast_x_robust_0.py").write_text("")
    assert not first_run_notice("run", io.StringIO())              # kernels are there


def test_a_real_render_into_an_empty_cache_says_so(tmp_path):
    """Two real processes (the caster memoises its kernels within one): the first, with an
    empty kernel cache, says it compiles; the second, which finds the kernels, does not."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, ISOBENCH_KERNEL_CACHE=str(tmp_path / "cache"))
    argv = [sys.executable, "-m", "isobench.bench.cli", "render", "sphere", "--size", "16"]
    first = subprocess.run(argv + ["-o", str(tmp_path / "s.png")], capture_output=True,
                           text=True, env=env, timeout=600)
    assert first.returncode == 0 and "compiling the numba kernels" in first.stderr
    second = subprocess.run(argv + ["-o", str(tmp_path / "t.png")], capture_output=True,
                            text=True, env=env, timeout=600)
    assert second.returncode == 0 and "compiling" not in second.stderr
