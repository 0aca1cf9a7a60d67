"""For the Ray tests: a sweep on the cluster at ADDRESS whose runs raise or kill their worker, then the
same sweep again over the same folder (resuming). Run as a script, so that Ray ships these functions
to its workers by value (they are not in an installed package). Writes OUT/driver.json."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from runner.scenario import Scenario
from runner.sweep import parse_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def flaky(scenario: Scenario, in_process: bool) -> dict:
    """Seed 13 raises in a 4 m/s wind and kills its worker process in a 6 m/s one (Ray runs a lost
    worker's task once more, then gives up); the others give their wind as their 'metrics'."""
    if scenario.environment.seed == 13:
        if scenario.environment.wind.startswith("4@"):
            raise RuntimeError("seed 13 is unlucky")
        os._exit(3)
    return {"reached": True, "wind": scenario.environment.wind, "pid": os.getpid()}


def main() -> int:
    address, out = sys.argv[1], Path(sys.argv[2])
    text = '[base]\nscenario = "paper/with_wind.toml"\n[axes]\nwind_speed_m_s = [4.0, 6.0]\nseed = [1, 13]\n'
    sweep = parse_sweep(text, source="crash.toml", directory=SCENARIOS)
    first: list[str] = []
    rows = run_sweep(sweep, out, address=address, task=flaky, report=first.append)
    again: list[str] = []
    resumed = run_sweep(sweep, out, address=address, workers=1, task=flaky, report=again.append)
    result = {"first": rows, "first_lines": first, "again": resumed, "again_lines": again}
    (out / "driver.json").write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
