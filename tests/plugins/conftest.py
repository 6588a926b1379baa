"""The out-of-tree plugin ``isobench-demo`` (tests/plugins/isobench_demo), installed for real.

CI installs it into the test venv (``.ci/run``: ``pip install ./tests/plugins/isobench_demo``).
Where it is not installed (a plain ``python -m pytest``), the fixture installs it with
``pip install --no-deps --target`` into a temporary folder (a real ``.dist-info`` with its entry
points) and puts that folder on ``sys.path`` and on the ``PYTHONPATH`` of the subprocesses.
"""

import importlib
import importlib.metadata
import os
import subprocess
import sys
from pathlib import Path

import pytest

from isobench.methods import registry

PLUGIN_DIR = Path(__file__).resolve().parent / "isobench_demo"


def _installed() -> bool:
    try:
        importlib.metadata.distribution("isobench-demo")
        return True
    except importlib.metadata.PackageNotFoundError:
        return False


@pytest.fixture(scope="session")
def demo_env(tmp_path_factory):
    """The environment for subprocesses that must see the plugin; registers it here too."""
    env = dict(os.environ)
    if not _installed():
        target = tmp_path_factory.mktemp("isobench-demo")
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                        str(target), str(PLUGIN_DIR)], check=True)
        sys.path.insert(0, str(target))
        importlib.invalidate_caches()
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(target),
                                                          env.get("PYTHONPATH")]))
    assert _installed()
    registry._LOADED_ENTRY_POINTS = False          # pick up the new distribution
    registry.load_entry_points()
    assert "sharp-trilinear" in registry.RESAMPLERS and "keys6" in registry.TRACERS
    return env
