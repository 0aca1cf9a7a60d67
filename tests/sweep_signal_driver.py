"""For the sweep's signal tests: a sweep whose runs each sleep 20 s, on two local workers, with the
command's own SIGINT/SIGTERM handler installed first (as `groundstation scenario sweep` does, so the
forked workers inherit it). Exit 130 when interrupted. Run as a script: python tests/sweep_signal_driver.py OUT"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from runner.cli import _interrupt
from runner.sweep import parse_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def sleepy(scenario, in_process: bool) -> dict:
    time.sleep(20.0)
    return {"reached": True}


def main() -> int:
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    text = '[base]\nscenario = "paper/with_wind.toml"\n[axes]\nseed = [1, 2, 3, 4, 5, 6]\n'
    sweep = parse_sweep(text, source="signals.toml", directory=SCENARIOS)
    try:
        run_sweep(sweep, Path(sys.argv[1]), workers=2, task=sleepy, report=lambda _: None)
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
