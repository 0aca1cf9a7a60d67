"""`python -m autopilot` is the `autopilot` command."""

import sys

from autopilot.cli import main

sys.exit(main())
