"""`sitl polar`: measure the boat's polar by sailing the model with the autopilot's own heading
controller and sail law (runner.polar_tool). The `sitl` command finds it through the entry point
group `sitl.commands`, so the simulator never imports the autopilot.

    sitl polar --tws 5 [--tws 8 ...] [--csv FILE] [--png FILE] [--pol FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import cast

from autopilot.control.params import ControlParams, load_control_params
from runner.polar_tool import (
    PolarPoint,
    PolarSettings,
    measure_polar,
    points_to_csv,
    to_polar,
)
from sailcommon.boat import ParamsError, load_boat_params, reference_boat_params
from sailcommon.cliutil import Parser, number
from sailcommon.polar import format_pol
from sitl.model import BoatModel

__all__ = ["main", "build_polar_parser"]


def build_polar_parser() -> argparse.ArgumentParser:
    positive = number("the value", minimum=0, exclusive=True)
    polar = Parser(
        prog="sitl polar",
        description="Measure the boat's polar: sail the 6-DoF model on every true wind angle 0-180 deg with the "
        "autopilot's heading controller and sail law, and report the steady speed, heel and leeway.",
    )
    polar.add_argument(
        "--tws",
        action="append",
        type=positive,
        required=True,
        metavar="M_S",
        help="true wind speed in m/s (repeat for several)",
    )
    polar.add_argument("--step-deg", type=positive, default=5.0, help="true wind angle step (default 5)")
    polar.add_argument("--csv", type=Path, help="write the points as CSV")
    polar.add_argument("--png", type=Path, help="write a polar plot (needs matplotlib: pip install 'sailsitl[plot]')")
    polar.add_argument("--pol", type=Path, help="write the speeds as a .pol table (knots; OpenCPN/qtVlm layout)")
    polar.add_argument("--boat", type=Path, help="boat parameter file (default: the reference boat)")
    polar.add_argument("--control", type=Path, help="control tuning file, a [control] table (default: built-in)")
    polar.add_argument("--settle-s", type=positive, default=240.0, help="settling time per point (default 240)")
    polar.add_argument("--average-s", type=positive, default=60.0, help="averaging window (default 60)")
    return polar


def format_table(points: Sequence[PolarPoint]) -> str:
    speeds = sorted({p.tws_m_s for p in points})
    angles = sorted({p.twa_deg for p in points})
    by_key = {(p.twa_deg, p.tws_m_s): p for p in points}
    header = f"{'TWA':>5} " + " ".join(f"{'TWS ' + format(w, 'g') + ' m/s: speed heel leeway':>36}" for w in speeds)
    lines = [header]
    for angle in angles:
        cells = []
        for w in speeds:
            p = by_key[(angle, w)]
            cells.append(f"{p.speed_m_s:>9.3f} {p.heel_deg:>6.1f} {p.leeway_deg:>6.1f} {p.status:>12}")
        lines.append(f"{angle:>5g} " + " ".join(cells))
    for w in speeds:
        upwind = max(
            (p for p in points if p.tws_m_s == w and p.status == "ok" and p.twa_deg < 90),
            key=lambda p: p.vmg_m_s,
            default=None,
        )
        fastest = max(
            (p for p in points if p.tws_m_s == w and p.status != "stalled"), key=lambda p: p.speed_m_s, default=None
        )
        summary = f"TWS {w:g} m/s:"
        if fastest:
            summary += f" fastest {fastest.speed_m_s:.3f} m/s at TWA {fastest.twa_deg:g};"
        if upwind:
            summary += f" best upwind VMG {upwind.vmg_m_s:.3f} m/s at TWA {upwind.twa_deg:g}"
        lines.append(summary)
    return "\n".join(lines)


def write_png(points: Sequence[PolarPoint], path: Path) -> None:
    try:
        import matplotlib
    except ImportError:
        raise SystemExit("sitl polar: --png needs matplotlib: pip install 'sailsitl[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.projections.polar import PolarAxes

    figure = plt.figure(figsize=(8, 7))
    axes = cast(PolarAxes, figure.add_subplot(projection="polar"))  # the stubs type it as plain Axes
    axes.set_theta_zero_location("N")
    axes.set_theta_direction(-1)
    axes.set_thetamin(0)
    axes.set_thetamax(180)
    for w in sorted({p.tws_m_s for p in points}):
        series = sorted((p for p in points if p.tws_m_s == w), key=lambda p: p.twa_deg)
        angles = np.radians([p.twa_deg for p in series])
        # A stalled course is a gap in the curve, not a line to the origin.
        speed = np.array([math.nan if p.status == "stalled" else p.speed_m_s for p in series])
        (line,) = axes.plot(angles, speed, label=f"TWS {w:g} m/s")
        unsteady = [(a, s) for a, s, p in zip(angles, speed, series, strict=True) if p.status == "unsteady"]
        if unsteady:
            axes.plot(*zip(*unsteady, strict=True), "x", color=line.get_color())
    axes.set_title("Boat speed [m/s] by true wind angle\n(x: unsteady; gaps: stalled, the course cannot be sailed)")
    axes.legend(loc="center left", bbox_to_anchor=(1.05, 0.5))
    figure.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(figure)


def run_polar(args: argparse.Namespace) -> int:
    try:
        boat = load_boat_params(args.boat) if args.boat else reference_boat_params()
        control = load_control_params(args.control) if args.control else ControlParams()
        settings = PolarSettings(settle_s=args.settle_s, average_s=args.average_s)
        points = measure_polar(
            BoatModel(boat), tws_m_s=args.tws, twa_step_deg=args.step_deg, control=control, settings=settings
        )
    except (ParamsError, ValueError) as err:
        print(f"sitl polar: {err}", file=sys.stderr)
        return 2
    print(format_table(points))
    try:
        if args.csv:
            args.csv.write_text(points_to_csv(points), encoding="utf-8")
            print(f"wrote {args.csv}")
        if args.pol:
            args.pol.write_text(format_pol(to_polar(points)), encoding="utf-8")
            print(f"wrote {args.pol}")
        if args.png:
            write_png(points, args.png)
            print(f"wrote {args.png}")
    except OSError as err:
        print(f"sitl polar: cannot write {err.filename}: {err.strerror}", file=sys.stderr)
        return 1
    return 0


def main(argv: Sequence[str]) -> int:
    return run_polar(build_polar_parser().parse_args(list(argv)))
