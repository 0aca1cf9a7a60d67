"""Soak: a multi-hour mission in lockstep; memory and time per simulated step at the start and at the end.

    python benchmarks/soak.py [--hours 2] [--in-process]

Laps of a four-mark course (beat, reach, run, reach) in 5 m/s with 0.8 m/s gusts (up to 120 laps, about
12 h; then a beat for a mark 50 km upwind), so the boat sails for the whole time, through the processes (sitl + autopilot + the runner, lockstep) or in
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
MAX_LAPS = 120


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
    for _ in range(min(laps, MAX_LAPS)):
        for x, y in MARKS:
            lines += ["[[waypoints]]", f"x_m = {x}", f"y_m = {y}", "acceptance_radius_m = 8.0"]
    # A mission holds 500 items: past MAX_LAPS laps (about 12 h) the boat beats on for a mark 50 km upwind,
    # which it cannot reach in the time, so the run lasts all the hours asked for.
    lines += ["[[waypoints]]", "x_m = 0.0", "y_m = 50000.0"]
    return "\n".join(lines) + "\n"


_TENTHS = tuple((f"{tenth / 10:.1f}", tenth / 10) for tenth in range(1, 10))


def cpu_s(pid: int) -> float:
    """The process's CPU time so far (user + system), s."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hours", type=float, default=2.0)
    parser.add_argument("--in-process", action="store_true")
    args = parser.parse_args()
    scenario = parse_scenario(scenario_text(args.hours), source="soak.toml")
    limit_s = scenario.max_sim_time_s
    # At 0, 10 %, 90 % and the end of the simulated time: (sim s, wall s, {process: (RSS MiB, CPU s)}).
    marks: dict[str, tuple[float, float, dict[str, tuple[float, float]]]] = {}

    def sample() -> dict[str, tuple[float, float]]:
        pids = {f"runner {os.getpid()}": os.getpid(), **{process_name(pid): pid for pid in children()}}
        return {name: (rss_mib(pid), cpu_s(pid)) for name, pid in pids.items()}

    def progress(sim_s: float, _x: float, _y: float) -> None:
        for label, fraction in (("start", 0.0), ("start+", 0.1), ("end", 0.9), ("end+", 0.999), *_TENTHS):
            if label not in marks and sim_s >= fraction * limit_s:
                marks[label] = (sim_s, time.perf_counter(), sample())

    start = time.perf_counter()
    if args.in_process:
        from runner.in_process import run_in_process

        record = run_in_process(scenario, progress=progress)
    else:
        from runner.processes import run_processes

        record = run_processes(scenario, progress=progress)
    end = time.perf_counter()
    sim_end = float(record.truth[-1, 0]) - record.release_s if len(record.truth) else 0.0
    reached = sorted({seq for _, seq in record.reached})
    print(
        f"soak: {args.hours:g} h simulated ({sim_end:.0f} s) in {end - start:.0f} s wall, "
        f"{'in one process' if args.in_process else 'through the processes'}; "
        f"{len(reached)} marks rounded; error: {record.error}"
    )
    first, last = ("start", "start+"), ("end", "end+")

    def per_step_ms(span: tuple[str, str], column: int | None = None, name: str = "") -> float:
        (sim0, wall0, at0), (sim1, wall1, at1) = marks[span[0]], marks[span[1]]
        steps = max(1.0, (sim1 - sim0) * 10)
        if column is None:
            return 1e3 * (wall1 - wall0) / steps
        return 1e3 * (at1[name][column] - at0[name][column]) / steps

    print("| measure | first tenth | last tenth | change |")
    print("|---|---|---|---|")
    wall = (per_step_ms(first), per_step_ms(last))
    print(f"| wall ms per 0.1 s step | {wall[0]:.3f} | {wall[1]:.3f} | {100 * (wall[1] / wall[0] - 1):+.1f} % |")
    for name in marks["start"][2]:
        if name not in marks["end+"][2]:
            continue
        cpu = (per_step_ms(first, 1, name), per_step_ms(last, 1, name))
        print(f"| {name}: CPU ms per step | {cpu[0]:.3f} | {cpu[1]:.3f} | {100 * (cpu[1] / cpu[0] - 1):+.1f} % |")
    for name in marks["start"][2]:
        if name not in marks["end+"][2]:
            continue
        rss = (marks["start+"][2][name][0], marks["end+"][2][name][0])
        print(
            f"| {name}: RSS MiB (after the first tenth's warm-up: each planner built once; at the start "
            f"{marks['start'][2][name][0]:.1f}) | {rss[0]:.1f} | {rss[1]:.1f} | {rss[1] - rss[0]:+.1f} MiB |"
        )
    names = [name for name in marks["start"][2] if name in marks["end+"][2]]
    spans = [("start", "0.1"), *((f"{t / 10:.1f}", f"{(t + 1) / 10:.1f}") for t in range(1, 9)), ("0.9", "end+")]
    print(
        "\nCPU ms per step, tenth by tenth: "
        + "; ".join(f"{name}: " + " ".join(f"{per_step_ms(span, 1, name):.3f}" for span in spans) for name in names)
    )
    return 0 if record.error is None else 1


if __name__ == "__main__":
    sys.exit(main())
