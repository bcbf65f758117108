"""Run the core's command line: ``python -m mtlx_core validate|format|info|eval|flatten …``."""

import sys

from .cli import main

sys.exit(main())
