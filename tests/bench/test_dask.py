"""The Dask executor (``isobench run --scheduler`` / ``--dask-local``) on a real LocalCluster of
2 worker processes and a tiny matrix: the same results as in-process, a worker killed mid-run
is survived, a task that keeps killing its workers fails the run with one message and no
results.json, the dashboard is off; and the option errors (dask missing, a bad or silent
scheduler) are one line and exit 2."""

import json
import os
import socket
import sys
import time

import pytest

from isobench.bench.cli.main import main
from isobench.bench.study.executors import TaskError, get_executor
from isobench.bench.study.matrix import run_matrix
from isobench.bench.study.scene_files import load_scenes
from isobench.methods.errors import InputError
from isobench.methods.parallel import threads as kernel_threads

try:
    import distributed
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:
    distributed = None
    WorkerPlugin = object

needs_dask = pytest.mark.skipif(distributed is None, reason="dask distributed is not "
                                "installed (the 'dask' extra: pip install -e '.[dask]')")


def on_cluster(test):
    """A test on the module's LocalCluster: needs dask; ``slow`` (it starts processes: about
    10 s for all of them here), which the default run includes."""
    return needs_dask(pytest.mark.slow(test))


TINY = """
name = "tiny-dask"
volume = "torus"
shape = [24, 24, 24]
size = [48, 48]
methods = ["trilinear/trilinear", "catmull-rom/tricubic"]
ref_factor = 2
sweeps = false
[camera]
rotate = [20, 30, 0]
frames = 2
step = 1.5
"""


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("dask") / "tiny.toml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def in_process(scene_file):
    """The reference run: in this process, one frame per task like the Dask runs below
    (``details.t_shape`` is the T grid of the last frame of a method's first task, so it
    depends on the batching, not on the executor)."""
    out = scene_file.parent / "in-process"
    assert main(["run", str(scene_file), "-q", "--no-report", "--frame-batch", "1",
                 "-o", str(out)]) == 0
    return json.loads((out / "results.json").read_text())


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster (2 worker processes, 1 thread each, no dashboard) for the module,
    made as ``--dask-local 2`` makes it."""
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])   # the plugins below
    ex = get_executor("dask", local=2)
    try:
        yield ex
    finally:
        ex.close()
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def _rows(results):
    """Each record without its timings (and the environment, run info): what must not
    depend on the executor. ``details`` keys ending in ``_s`` are times."""
    keep = ("scene", "label", "resample", "trace", "kind", "series", "params", "frames",
            "metrics", "key")
    return [{**{k: r[k] for k in keep},
             "details": {k: v for k, v in r["details"].items() if not k.endswith("_s")}}
            for r in results["records"]]


class _KillWorker(WorkerPlugin):
    """Test-only worker plugin: ``os._exit`` the worker as a task whose key starts with
    ``prefix`` (the executor names keys after the task's function) begins executing;
    ``once``: only the first such task (across all workers and restarts: an exclusive marker
    file)."""

    def __init__(self, marker, prefix="task_frames", once=True):
        self.marker, self.prefix, self.once = str(marker), prefix, once

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing" or not str(key).startswith(self.prefix):
            return
        if self.once:
            try:
                os.close(os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return
        os._exit(1)


def _unregister(ex, name):
    """Remove a worker plugin once the workers that it killed have been restarted (a
    failed broadcast to a dying worker still removes it from the scheduler, whose restarted
    workers then come up without it)."""
    from distributed.comm.core import CommClosedError
    for attempt in range(5):
        ex.client.wait_for_workers(2, timeout=60)
        try:
            ex.client.unregister_worker_plugin(name)
            return
        except ValueError as exc:
            if "does not exist" in str(exc):
                return
            raise
        except (CommClosedError, OSError):
            if attempt == 4:
                raise
            time.sleep(1)


def _profiling():
    import dask
    return dask.config.get("distributed.worker.profile.enabled")


def _fail_noted(note, *args):
    with open(note, "a") as fh:
        fh.write("tried\n")
    raise ValueError("a bad volume")


# -- option errors (no cluster) ------------------------------------------------------------

def _one_line_error(capsys, argv, needle, out):
    assert main(argv + ["-q", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("isobench: error:"), err
    assert needle in err, err
    assert not (out / "results.json").exists()


@pytest.mark.parametrize("option", [["--dask-local", "2"], ["--scheduler", "tcp://h:8786"]])
def test_without_dask_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path, scene_file,
                                              option):
    monkeypatch.setitem(sys.modules, "distributed", None)     # import distributed fails
    _one_line_error(capsys, ["run", str(scene_file), *option], "pip install 'isobench[dask]'",
                    tmp_path / "out")


def test_conflicting_options_are_one_line_and_exit_2(capsys, tmp_path, scene_file):
    out = tmp_path / "out"
    for argv, needle in [(["--scheduler", "tcp://h:1", "--dask-local", "2"], "one or the other"),
                         (["--executor", "process", "--dask-local", "2"], "does not go with"),
                         (["--executor", "dask"], "needs --scheduler"),
                         (["--jobs", "2", "--dask-local", "2"], "--jobs")]:
        _one_line_error(capsys, ["run", str(scene_file), *argv], needle, out)


@needs_dask
def test_bad_or_silent_scheduler_is_one_line_and_exit_2(capsys, tmp_path, scene_file):
    out = tmp_path / "out"
    for bad in ("localhost", "tcp://h:port", "http://h:8786", "tcp://h:99999", "tcp://:1"):
        _one_line_error(capsys, ["run", str(scene_file), "--scheduler", bad],
                        "expected a Dask scheduler address tcp://HOST:PORT", out)
    with socket.socket() as s:                # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    _one_line_error(capsys, ["run", str(scene_file), "--scheduler", f"tcp://127.0.0.1:{port}",
                             "--scheduler-timeout", "1"], "no Dask scheduler answered", out)
    assert time.perf_counter() - t0 < 15
    with pytest.raises(InputError, match="one of them"):
        get_executor("dask")


def test_tasks_carry_no_volume_and_the_reference_is_computed_once(scene_file, tmp_path):
    """What a Dask task ships: the scene, the method, frame indices and paths, never a volume
    array; the reference is one task per scene, whose frames later tasks read by path. (The
    scoring tasks receive the render tasks' hit buffers: results, by design.)"""
    import pickle

    from isobench.bench.study.executors import InProcessExecutor

    class Recording(InProcessExecutor):
        def __init__(self):
            self.sizes = {}

        def map(self, fn, args_list, on_done=None):
            self.sizes.setdefault(fn.__name__, []).extend(len(pickle.dumps(a))
                                                          for a in args_list)
            return super().map(fn, args_list, on_done)

        map_untimed = map                # the references and the scoring, recorded alike

    ex = Recording()
    run_matrix(load_scenes(scene_file), tmp_path / "out", ex, progress=False, report=False,
               frame_batch=1)
    # one render task per method x frame batch x pass (the default 3 repeats)
    assert len(ex.sizes["task_reference"]) == 1 and len(ex.sizes["task_frames"]) == 4 * 3
    volume_bytes = 24 ** 3 * 4
    assert max(ex.sizes["task_reference"] + ex.sizes["task_frames"]) < volume_bytes / 4


# -- a real LocalCluster -------------------------------------------------------------------

@on_cluster
def test_cluster_has_no_dashboard_and_one_thread_per_worker(cluster):
    import urllib.error
    import urllib.request
    info = cluster.client.scheduler_info()
    assert len(info["workers"]) == 2
    servers = [("127.0.0.1", info["services"].get("dashboard"))] + \
        [(w["host"], w["services"].get("dashboard")) for w in info["workers"].values()]
    assert info["services"].get("dashboard") != 8787
    for host, port in servers:            # the plain HTTP servers (health, metrics), if any
        if port is not None:
            with pytest.raises(urllib.error.HTTPError) as err:
                urllib.request.urlopen(f"http://{host}:{port}/status", timeout=5)
            assert err.value.code == 404                        # no dashboard page
    assert set(cluster.client.nthreads().values()) == {1}
    pids = cluster.client.run(os.getpid)
    assert os.getpid() not in pids.values() and len(set(pids.values())) == 2   # processes
    assert set(cluster.client.run(kernel_threads).values()) == \
        {max(1, len(os.sched_getaffinity(0)) // 2)}
    assert set(cluster.client.run(_profiling).values()) == {False}
    assert set(cluster.client.run(os.getenv, "MALLOC_TRIM_THRESHOLD_").values()) == \
        {os.environ.get("MALLOC_TRIM_THRESHOLD_")}            # glibc's default, as here
    assert cluster.describe().startswith("dask (LocalCluster, 2 workers x 1 thread")


@on_cluster
def test_same_results_as_in_process(cluster, in_process, scene_file, tmp_path):
    """Through the CLI, on the cluster's scheduler, one frame per task."""
    out = tmp_path / "out"
    address = cluster.cluster.scheduler_address
    assert main(["run", str(scene_file), "-q", "--no-report", "--frame-batch", "1",
                 "--scheduler", address, "-o", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["run"]["executor"] == f"dask ({address}, 2 workers, 2 threads)"
    assert res["run"]["tasks"] == 1 + 2 * 2 * 3 + 2      # reference, renders x 3 passes, finishes
    assert _rows(res) == _rows(in_process)
    assert len(res["records"]) == 2


@on_cluster
def test_a_task_error_names_the_task_and_is_not_retried(cluster, scene_file, tmp_path):
    [scene] = load_scenes(scene_file)
    note = tmp_path / "tries"
    with pytest.raises(TaskError) as info:
        cluster.map(_fail_noted, [(str(note), scene, scene.methods[0], (0, 1))])
    msg = str(info.value)
    assert "scene 'tiny-dask'" in msg and "method 'trilinear/trilinear'" in msg
    assert "frames 0-1" in msg and "ValueError: a bad volume" in msg
    assert note.read_text() == "tried\n"                    # a task's own error: no retry


@on_cluster
def test_a_worker_killed_mid_run_is_survived(cluster, in_process, scene_file, tmp_path):
    marker = tmp_path / "killed"
    pids = set(cluster.client.run(os.getpid).values())
    cluster.client.register_plugin(_KillWorker(marker), name="kill-once")
    try:
        results = run_matrix(load_scenes(scene_file), tmp_path / "out", cluster,
                             progress=False, report=False, frame_batch=1)
    finally:
        _unregister(cluster, "kill-once")
    assert marker.exists()                                   # a worker did die
    assert set(cluster.client.run(os.getpid).values()) != pids   # ... and was restarted
    assert _rows(results) == _rows(in_process)               # all rows, same numbers


@on_cluster
def test_a_task_that_kills_every_worker_fails_the_run_with_no_results(cluster, scene_file,
                                                                       tmp_path):
    out = tmp_path / "out"
    cluster.client.register_plugin(_KillWorker(tmp_path / "unused", once=False),
                                   name="kill-always")
    try:
        with pytest.raises(TaskError) as info:
            run_matrix(load_scenes(scene_file), out, cluster, progress=False, report=False)
    finally:
        _unregister(cluster, "kill-always")
    msg = str(info.value)
    assert msg.startswith("task_frames (scene 'tiny-dask', method '")
    assert "died (2 tries" in msg
    assert not (out / "results.json").exists() and not (out / "results.csv").exists()
