"""``python -m baselines`` is ``python -m baselines.evaluate``."""

import sys

from .evaluate import main

sys.exit(main())
