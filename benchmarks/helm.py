"""The helm in turns, on the closed loop: bear-aways, tacks, gybes and held courses, calm and in waves.

    python benchmarks/helm.py [--quick]

5 m/s of true wind; waves travel with the wind. Each manoeuvre starts after 100 s settled on the first
course; settle = the course through the water within 5 deg for good; RMS course error over the last 30 s
of 90; "at limit" = the share of the 90 s with the rudder command at or past its 15 deg limit. The held courses start on
the course and are judged by their RMS error over the last 60 s of 150. One core, in process.
"""

from __future__ import annotations

import argparse
import math
import platform
import time

from runner.helm_trials import SEAS, hold_course, manoeuvre, yaw_authority
from runner.polar_tool import wind_for
from sitl.model import BoatModel

BEAR_AWAY = [(45.0, 150.0), (45.0, 170.0), (80.0, 150.0), (80.0, 170.0), (140.0, 170.0)]
TACKS = [45.0, 60.0]
GYBES = [150.0, 160.0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the bear-aways and tacks only, no held courses")
    args = parser.parse_args(argv)
    model = BoatModel()
    started = time.perf_counter()
    print(f"# helm trials, 5 m/s, {platform.machine()}, Python {platform.python_version()}")
    print(
        "| sea | manoeuvre (TWA) | settle, s | RMS course error, deg | rudder at limit | boom crossings | speed after, m/s |"
    )
    print("|---|---|---|---|---|---|---|")
    for sea in SEAS:
        trials = [(f"bear away {a:.0f} -> {b:.0f}", dict(from_twa_deg=a, to_twa_deg=b)) for a, b in BEAR_AWAY]
        trials += [(f"tack {a:.0f}", dict(from_twa_deg=a, to_twa_deg=a, other_side=True)) for a in TACKS]
        trials += [(f"gybe {a:.0f}", dict(from_twa_deg=a, to_twa_deg=a, other_side=True)) for a in GYBES]
        for name, kwargs in trials:
            r = manoeuvre(model, sea=sea, **kwargs)  # type: ignore[arg-type]
            settle = "never" if math.isinf(r.settle_s) else f"{r.settle_s:.1f}"
            print(
                f"| {sea.name} | {name} | {settle} | {r.rms_course_error_deg:.1f} | {100 * r.rudder_at_limit:.0f} % "
                f"| {r.boom_crossings} | {r.final_speed_m_s:.2f} |",
                flush=True,
            )
    if not args.quick:
        print()
        print(
            "| sea | course held (TWA) | RMS course error, deg | rudder at limit | speed, m/s "
            "| beyond the helm's authority | yaw demand / rudder authority, p95 |"
        )
        print("|---|---|---|---|---|---|---|")
        for sea in SEAS[1:]:
            for twa in range(40, 181, 20):
                r = hold_course(model, twa_deg=float(twa), sea=sea)
                wind = wind_for(twa_rad=math.radians(twa), tws_m_s=5.0)
                authority = yaw_authority(model, r.trajectory, wind_xy_m_s=wind, wave=sea.wave(wind))
                print(
                    f"| {sea.name} | {twa} | {r.rms_course_error_deg:.1f} | {100 * r.rudder_at_limit:.0f} % "
                    f"| {r.final_speed_m_s:.2f} | {100 * authority.beyond_share:.0f} % "
                    f"| {authority.demand_ratio_p95:.2f} |",
                    flush=True,
                )
    print(f"\n{time.perf_counter() - started:.0f} s of wall time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
