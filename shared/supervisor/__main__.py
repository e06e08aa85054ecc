"""``python -m shared.supervisor``: the same as ``waggle up``."""

import sys

from shared.supervisor.cli import main

sys.exit(main())
