"""``python -m easc ...``: the same as the ``easc`` command."""

import sys

from .cli import main

sys.exit(main())
