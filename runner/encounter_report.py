"""The encounter sweeps judged against issue 26's goals (docs/results.md, "Other vessels"):

    python -m runner.encounter_report scenarios/sweeps/encounters_sailing.toml=out/encounters-sailing ...

reads each sweep's runs.jsonl (runner.sweep; SWEEP_FILE=OUT_DIR pairs) and prints, in markdown:

- collisions: runs in which any vessel came within 2 lengths (the larger) of the vehicle;
- give-way encounters (the rule monitor's, runner.colregs_monitor) with the give-way action taken by TCPA >= 30 s,
  and those that passed astern;
- stand-on encounters in which the vehicle held course until the other vessel's action had failed;
- the time to the target over the same run with no traffic (each run's scenario without its vessels, sailed in
  process on the same seed and wind), at the median, with the spread;
- the same by encounter type.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "summary"]


Key = tuple[str, str, int]
"""(base scenario file, wind, seed): the runs that share a no-traffic twin"""


def _rows(sweep_file: Path, directory: Path) -> list[tuple[dict[str, Any], Any]]:
    """(row, its run's scenario) of every finished run with vessels."""
    from runner.sweep_spec import load_sweep

    scenarios = {run.run_id: run.scenario for run in load_sweep(sweep_file).runs}
    rows = []
    for line in (directory / "runs.jsonl").read_text(encoding="utf-8").splitlines():
        if line.strip():
            row = json.loads(line)
            if "vessels" in row and row.get("run_id") in scenarios:
                rows.append((row, scenarios[row["run_id"]]))
    return rows


def _key(scenario: Any) -> Key:
    return (scenario.source, scenario.environment.wind, scenario.environment.seed)


def _baseline_times(runs: list[tuple[dict[str, Any], Any]]) -> dict[Key, float | None]:
    """The time to the target with no traffic for each distinct (scenario, wind, seed): sailed in process."""
    from runner.in_process import PlannerCache, run_in_process
    from runner.metrics import summarise

    cache = PlannerCache()
    times: dict[Key, float | None] = {}
    for _, scenario in runs:
        key = _key(scenario)
        if key not in times:
            quiet = dataclasses.replace(scenario, vessels=(), vessel_tables=(), declared_vessels=())
            times[key] = summarise(quiet, run_in_process(quiet, planners=cache))["time_to_target_s"]
    return times


def _percent(count: int, total: int) -> str:
    return f"{count}/{total} ({100.0 * count / total:.1f} %)" if total else "0/0"


def summary(runs: Sequence[tuple[dict[str, Any], Any]], baselines: dict[Key, float | None]) -> str:
    rows = [row for row, _ in runs]
    vessels = [(row, v) for row in rows for v in row["vessels"]]
    collisions = [row for row in rows if any(v["collision"] for v in row["vessels"])]
    give_way = [v for _, v in vessels if v["vehicle_role"] == "give-way"]
    stand_on = [v for _, v in vessels if v["vehicle_role"] == "stand-on" and not v.get("giving_way_to_another")]
    in_time = [v for v in give_way if v["action_in_time"]]
    astern = [v for v in give_way if v["encounter"] == "overtaking" or v["passed_astern"]]
    held = [v for v in stand_on if v["held_until_failed"]]
    ratios = []
    unreached = 0
    for row, scenario in runs:
        base = baselines.get(_key(scenario))
        if row["time_to_target_s"] is None or base is None:
            unreached += 1
            continue
        ratios.append(row["time_to_target_s"] / base)
    least = min((v["min_cpa_m"] for _, v in vessels), default=float("nan"))
    lines = [
        f"- runs: {len(rows)}, vessel encounters judged: {len(vessels)} "
        f"({len(give_way)} give-way, {len(stand_on)} stand-on, "
        f"{sum(1 for _, v in vessels if v['vehicle_role'] == 'none')} never a risk of collision after the start)",
        f"- collisions (CPA under 2 lengths): {len(collisions)}; least range over every run {least:.1f} m",
        f"- give-way action by TCPA >= 30 s: {_percent(len(in_time), len(give_way))}; passed astern (or, "
        f"overtaking, clear): {_percent(len(astern), len(give_way))}",
        f"- stand-on, course held until the other's action had failed: {_percent(len(held), len(stand_on))}",
    ]
    if ratios:
        quartiles = statistics.quantiles(ratios, n=4) if len(ratios) >= 2 else [ratios[0]] * 3
        lines.append(
            f"- time to the target over the same run without traffic: median {100 * (statistics.median(ratios) - 1):+.1f} %"
            f" (quartiles {100 * (quartiles[0] - 1):+.1f} % to {100 * (quartiles[2] - 1):+.1f} %, worst "
            f"{100 * (max(ratios) - 1):+.1f} %); {unreached} runs did not reach the target"
        )
    by_type: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    for _, v in vessels:
        by_type[v["encounter"]].append(v)
    lines += [
        "",
        "| encounter | judged | vehicle | in time / held | astern | least range m |",
        "|---|---|---|---|---|---|",
    ]
    for encounter, group in sorted(by_type.items()):
        roles = collections.Counter(v["vehicle_role"] for v in group)
        role = ", ".join(f"{name} {count}" for name, count in sorted(roles.items()))
        good = [v for v in group if v["action_in_time"] or v["held_until_failed"]]
        judged = [v for v in group if v["vehicle_role"] != "none" and not v.get("giving_way_to_another")]
        sterns = [v for v in group if v["vehicle_role"] == "give-way"]
        astern_count = sum(1 for v in sterns if v["passed_astern"] or v["encounter"] == "overtaking")
        lines.append(
            f"| {encounter} | {len(group)} | {role} | {_percent(len(good), len(judged))} | "
            f"{_percent(astern_count, len(sterns))} | {min(v['min_cpa_m'] for v in group):.1f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runner.encounter_report", description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", metavar="SWEEP_FILE=OUT_DIR", help="a sweep file and its output directory")
    args = parser.parse_args(argv)
    runs = []
    for pair in args.sweeps:
        sweep_file, equals, directory = pair.partition("=")
        if not equals:
            parser.error(f"{pair!r} is not SWEEP_FILE=OUT_DIR")
        runs += _rows(Path(sweep_file), Path(directory))
    if not runs:
        print("no finished runs with vessels in those directories", file=sys.stderr)
        return 1
    print(summary(runs, _baseline_times(runs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
