"""Soak: a multi-hour mission in lockstep; memory and time per simulated step at the start and at the end.

    python benchmarks/soak.py [--hours 2] [--in-process]

Laps of a four-mark course (beat, reach, run, reach) in 5 m/s with 0.8 m/s gusts, enough of them to keep
the boat sailing for the whole time, through the processes (sitl + autopilot + the runner, lockstep) or in
one process. Prints the wall milliseconds per simulated 0.1 s step over the first and the last tenth of
the run, and the resident memory of each process then.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

from runner.scenario import parse_scenario

MARKS = ((0.0, 60.0), (50.0, 60.0), (50.0, 0.0), (0.0, 0.0))


def rss_mib(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def children() -> list[int]:
    found = []
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        found += [int(pid) for pid in (task / "children").read_text().split()]
    return found


def process_name(pid: int) -> str:
    """'sitl 1234' or 'autopilot 1235': the module a child runs (python -m NAME), by its command line."""
    try:
        words = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return f"child {pid}"
    for flag, name in itertools.pairwise(words):
        if flag == b"-m":
            return f"{name.decode(errors='replace')} {pid}"
    return f"child {pid}"


def scenario_text(hours: float) -> str:
    laps = int(hours * 3600 / 300) + 2  # a lap takes about 5 minutes: more than enough
    lines = ['name = "soak"', "[environment]", 'wind = "5@-90"', "gusts = 0.8", "seed = 3", "[run]"]
    lines.append(f"max_sim_time_s = {hours * 3600:g}")
    for _ in range(min(laps, 120)):
        for x, y in MARKS:
            lines += ["[[waypoints]]", f"x_m = {x}", f"y_m = {y}", "acceptance_radius_m = 8.0"]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hours", type=float, default=2.0)
    parser.add_argument("--in-process", action="store_true")
    args = parser.parse_args()
    scenario = parse_scenario(scenario_text(args.hours), source="soak.toml")
    limit_s = scenario.max_sim_time_s
    marks: dict[str, tuple[float, float, dict[str, float]]] = {}

    def progress(sim_s: float, _x: float, _y: float) -> None:
        for label, fraction in (("start", 0.0), ("start+", 0.1), ("end", 0.9)):
            if label not in marks and sim_s >= fraction * limit_s:
                pids = {f"runner {os.getpid()}": os.getpid(), **{process_name(pid): pid for pid in children()}}
                marks[label] = (sim_s, time.perf_counter(), {name: rss_mib(pid) for name, pid in pids.items()})

    start = time.perf_counter()
    if args.in_process:
        from runner.in_process import run_in_process

        record = run_in_process(scenario, progress=progress)
    else:
        from runner.processes import run_processes

        record = run_processes(scenario, progress=progress)
    end = time.perf_counter()
    sim_end = float(record.truth[-1, 0]) - record.release_s if len(record.truth) else 0.0
    marks["finish"] = (sim_end, end, {})
    reached = sorted({seq for _, seq in record.reached})
    print(
        f"soak: {args.hours:g} h simulated ({sim_end:.0f} s) in {end - start:.0f} s wall, "
        f"{'in one process' if args.in_process else 'through the processes'}; "
        f"{len(reached)} marks rounded; error: {record.error}"
    )
    first_ms = 1e3 * (marks["start+"][1] - marks["start"][1]) / max(1.0, (marks["start+"][0] - marks["start"][0]) * 10)
    last_ms = 1e3 * (marks["finish"][1] - marks["end"][1]) / max(1.0, (marks["finish"][0] - marks["end"][0]) * 10)
    print(f"wall ms per 0.1 s step: first tenth {first_ms:.2f}, last tenth {last_ms:.2f}")
    for name in marks["start"][2]:
        print(
            f"RSS {name}: {marks['start'][2][name]:.1f} MiB at the start, {marks['end'][2].get(name, float('nan')):.1f} MiB at 90 %"
        )
    return 0 if record.error is None else 1


if __name__ == "__main__":
    sys.exit(main())
