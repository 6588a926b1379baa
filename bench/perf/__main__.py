"""``python -m isobench.bench.perf``: the performance benchmark (:mod:`bench.perf.suite`)."""

import sys

from isobench.bench.perf.suite import main

sys.exit(main())
