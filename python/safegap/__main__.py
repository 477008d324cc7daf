"""``python -m safegap``: the ``safegap`` command line."""

import sys

from safegap.cli import main

sys.exit(main())
