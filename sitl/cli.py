"""The `sitl` command.

sitl [--wind 5@-135] [--lockstep] ...      run the simulator (MAVLink over UDP)
sitl polar --tws 5 [--tws 8 ...] ...       measure the boat's polar (a sub-command the runner adds)

Sub-commands come from the entry point group `sitl.commands` (a function of the remaining
arguments -> exit code), so the simulator imports none of the programs that add them.
"""

from __future__ import annotations

import importlib.metadata
import sys
from collections.abc import Sequence

PLUGIN_GROUP = "sitl.commands"


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-"):
        for entry in importlib.metadata.entry_points(group=PLUGIN_GROUP, name=argv[0]):
            return int(entry.load()(argv[1:]))
    from sitl.run_cli import run_simulator

    return run_simulator(argv)


if __name__ == "__main__":
    sys.exit(main())
