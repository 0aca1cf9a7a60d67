"""python -m runner scenario run FILE ...: the same as `groundstation scenario ...`."""

import sys

from runner.cli import main

sys.exit(main())
