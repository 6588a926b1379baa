import importlib.abc
import os
import sys

os.environ.setdefault("ISOBENCH_KERNEL_CACHE", os.path.join(os.path.dirname(__file__), "..",
                                                            ".cache"))

#: The floors' folder names: importable only as isobench.<name>. The repository root is on
#: sys.path under pytest, so without this guard a stray ``import methods`` would still work here
#: and fail for users (a wheel installs no such top-level package).
BARE_NAMES = frozenset({"methods", "metrics", "reports", "bench"})


class _BareFloorImports(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname.partition(".")[0] in BARE_NAMES:
            raise ModuleNotFoundError(f"No module named {fullname!r} (use isobench.{fullname})",
                                      name=fullname)
        return None


sys.meta_path.insert(0, _BareFloorImports())
