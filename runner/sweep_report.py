"""A sweep's report: DIR/report.md and its figures, from the rows of DIR/runs.jsonl (pure: rows in, files out).

Per planner: success and the median time to the target by the true wind angle of the target (the angle
between the wind's "from" and the bearing from the start to the target), the distribution of the
closest approach to an obstacle and of the solve times, how closely the boat sailed its plans
(plan_tracking_m, course_error_deg), and the worst runs, each with what replays it.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["write_report", "TWA_BIN_DEG"]

TWA_BIN_DEG = 15.0
"""the true wind angle of the target, binned this wide in the figures"""
_WORST = 12


def write_report(
    rows: Sequence[dict[str, Any]], out: Path, *, spec: str, replay: Callable[[str], str | None] | None = None
) -> Path:
    """out/report.md and out/sweep-*.png for these rows; spec: the sweep file, for the replay commands.
    replay: a run id's scenario file text (runner.sweep_spec.replay_text): each worst run is written to
    out/replay/SCENARIO_SHA.toml, for `groundstation scenario run`."""
    planners = sorted({str(row.get("planner")) for row in rows})
    figures = [
        _by_angle(rows, planners, out / "sweep-success.png", "reached the target, %", _success),
        _by_angle(rows, planners, out / "sweep-time.png", "time to the target, median, s", _median_time),
        _distribution(rows, planners, out / "sweep-clearance.png", "closest approach to an obstacle, m", _clearance),
        _distribution(rows, planners, out / "sweep-solve.png", "planner solve time, run median, ms", _solve, log=True),
    ]
    lines = [
        f"# Sweep: {spec}",
        "",
        f"{len(rows)} runs; {sum(r.get('status') != 'ok' for r in rows)} crashed. Medians with the range or the "
        "interquartile range in brackets; times are simulated seconds from the release.",
        "",
        "| planner | runs | reached | crashed | time to target, s | closest approach, m | solve median, ms "
        "| plan tracking median, m | plan tracking p95, m | course error median, deg | course error p95, deg |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for planner in planners:
        mine = [r for r in rows if str(r.get("planner")) == planner]
        ok = [r for r in mine if r.get("status") == "ok"]
        reached = [r for r in ok if r.get("reached")]
        times = [r["time_to_target_s"] for r in reached if r.get("time_to_target_s") is not None]
        clearance = [c for r in ok if (c := _clearance(r)) is not None]
        solves = [s for r in ok if (s := _solve(r)) is not None]
        following = [
            _quartiles([v for r in ok if (v := _statistic(r, key, statistic)) is not None])
            for key, statistic in _FOLLOWING
        ]
        lines.append(
            f"| {planner} | {len(mine)} | {len(reached)} ({100 * len(reached) / max(1, len(mine)):.0f} %) | "
            f"{len(mine) - len(ok)} | {_quartiles(times)} | {_median_min(clearance)} | {_quartiles(solves)} | "
            + " | ".join(following)
            + " |"
        )
    lines += ["", *(f"![{path.stem}]({path.name})" for path in figures if path is not None), ""]
    lines += [
        "## The worst runs",
        "",
        "Crashed first, then not reached, then the closest approach, then the slowest. Each is a scenario file "
        "of its own (the base with the run's values): `groundstation scenario run FILE` replays it (add "
        "`--report DIR --rerun` to watch it), or `groundstation scenario sweep "
        f"{spec} --out DIR --only RUN_ID` runs it again in the sweep (the same scenario, the same seed).",
        "",
        "| run | planner | seed | status | reached | time, s | closest, m | replay | reason |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in sorted(rows, key=_badness)[:_WORST]:
        reason = str(row.get("reason") or row.get("error") or "; ".join(row.get("failures") or []))
        lines.append(
            f"| `{row['run_id']}` | {row.get('planner')} | {row.get('seed')} | {row.get('status')} | "
            f"{row.get('reached')} | {_number(row.get('time_to_target_s'))} | {_number(_clearance(row))} | "
            f"{_replay_command(row, out, replay)} | {reason.replace('|', '/')[:160]} |"
        )
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _replay_command(row: dict[str, Any], out: Path, replay: Callable[[str], str | None] | None) -> str:
    text = replay(str(row["run_id"])) if replay is not None else None
    if text is None or not isinstance(row.get("scenario_sha"), str):
        return "–"
    path = out / "replay" / f"{row['scenario_sha']}.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text, encoding="utf-8")
    in_process = " --in-process" if row.get("backend") == "in-process" else ""
    return f"`groundstation scenario run {path}{in_process}`"


def _success(rows: list[dict[str, Any]]) -> float | None:
    return 100.0 * sum(bool(r.get("reached")) and r.get("status") == "ok" for r in rows) / len(rows) if rows else None


def _median_time(rows: list[dict[str, Any]]) -> float | None:
    times = [r["time_to_target_s"] for r in rows if r.get("reached") and r.get("time_to_target_s") is not None]
    return statistics.median(times) if times else None


def _clearance(row: dict[str, Any]) -> float | None:
    value = row.get("min_clearance_m")
    return float(value) if isinstance(value, (int, float)) else None


def _solve(row: dict[str, Any]) -> float | None:
    stats = row.get("planner_solve_ms")
    return float(stats["median"]) if isinstance(stats, dict) and stats.get("median") is not None else None


_FOLLOWING = (
    ("plan_tracking_m", "median"),
    ("plan_tracking_m", "p95"),
    ("course_error_deg", "median"),
    ("course_error_deg", "p95"),
)
"""the plan-following columns: each run's figure (runner.metrics.summarise), over the runs"""


def _statistic(row: dict[str, Any], key: str, statistic: str) -> float | None:
    """One figure of a result's statistics table (plan_tracking_m's p95, ...), None when the run has none."""
    table = row.get(key)
    value = table.get(statistic) if isinstance(table, dict) else None
    return float(value) if isinstance(value, (int, float)) else None


def _badness(row: dict[str, Any]) -> tuple:
    clearance = _clearance(row)
    time = row.get("time_to_target_s")
    return (
        row.get("status") == "ok",
        bool(row.get("reached")),
        math.inf if clearance is None else clearance,
        -(time or 0.0),
        str(row.get("run_id")),
    )


def _bin(row: dict[str, Any]) -> float | None:
    angle = row.get("target_twa_deg")
    if not isinstance(angle, (int, float)):
        return None
    return min(180.0 - TWA_BIN_DEG / 2, (math.floor(angle / TWA_BIN_DEG) + 0.5) * TWA_BIN_DEG)


def _by_angle(rows, planners, path: Path, ylabel: str, measure) -> Path | None:
    figure = Figure(figsize=(6.4, 3.6))
    axes = figure.add_subplot()
    drawn = False
    for planner in planners:
        bins: dict[float, list[dict[str, Any]]] = {}
        for row in rows:
            centre = _bin(row)
            if str(row.get("planner")) == planner and centre is not None:
                bins.setdefault(centre, []).append(row)
        points = sorted((centre, measure(chosen)) for centre, chosen in bins.items())
        points = [(x, y) for x, y in points if y is not None]
        if points:
            axes.plot([x for x, _ in points], [y for _, y in points], marker="o", label=planner)
            drawn = True
    if not drawn:
        return None
    axes.set_xlabel(f"true wind angle of the target, deg (bins of {TWA_BIN_DEG:g})")
    axes.set_ylabel(ylabel)
    axes.set_xlim(0, 180)
    axes.grid(alpha=0.3)
    axes.legend()
    figure.tight_layout()
    FigureCanvasAgg(figure).print_png(str(path))
    return path


def _distribution(rows, planners, path: Path, xlabel: str, measure, *, log: bool = False) -> Path | None:
    values = {p: [v for r in rows if str(r.get("planner")) == p and (v := measure(r)) is not None] for p in planners}
    values = {p: v for p, v in values.items() if v}
    if not values:
        return None
    figure = Figure(figsize=(6.4, 0.8 + 0.6 * len(values)))
    axes = figure.add_subplot()
    axes.boxplot(list(values.values()), vert=False, whis=(0, 100))
    axes.set_yticks(range(1, len(values) + 1), list(values))  # (boxplot's own labels argument changed name in 3.9)
    if log:
        axes.set_xscale("log")
    axes.set_xlabel(xlabel)
    axes.grid(alpha=0.3, axis="x")
    figure.tight_layout()
    FigureCanvasAgg(figure).print_png(str(path))
    return path


def _quartiles(values: list[float]) -> str:
    if not values:
        return "–"
    if len(values) < 4:
        return f"{statistics.median(values):.1f}"
    low, middle, high = statistics.quantiles(values, n=4)
    return f"{middle:.1f} ({low:.1f}–{high:.1f})"


def _median_min(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} (worst {min(values):.2f})" if values else "–"


def _number(value: Any) -> str:
    return f"{value:.2f}" if isinstance(value, (int, float)) else "–"
