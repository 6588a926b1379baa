"""``python -m isobench.bench.cli``: the ``isobench`` command."""

import sys

from isobench.bench.cli.main import main

sys.exit(main())
