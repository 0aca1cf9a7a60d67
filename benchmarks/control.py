"""Cost of the inner loop: microseconds per controller update, closed-loop real-time factor.

    python benchmarks/control.py [--duration 600]

The heading update and the sail law are timed alone over many calls; the
closed loop (6-DoF model + heading controller every 0.1 s + sail law every
2 s, in one process) sails a beam reach and a close reach at 5 m/s true wind.
"""

from __future__ import annotations

import argparse
import math
import platform
import time

from autopilot.control.heading import (
    HeadingControllerState,
    design_heading_gains,
    update_heading,
)
from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad
from runner.closed_loop import ClosedLoop, start_state
from runner.polar_tool import wind_for
from sailcommon import state as S
from sailcommon.boat import reference_boat_params
from sitl.model import BoatModel

CALLS = 200_000


def time_heading_update() -> float:
    boat, params = reference_boat_params(), ControlParams()
    gains = design_heading_gains(boat, params)
    state = HeadingControllerState()
    start = time.perf_counter()
    for i in range(CALLS):
        command = update_heading(
            state,
            heading_ref_rad=0.3,
            heading_rad=0.001 * (i % 100),
            yaw_rate_rad_s=0.01,
            speed_m_s=0.8,
            roll_rad=0.05,
            drift_rad=0.01,
            dt_s=0.1,
            gains=gains,
            params=params,
        )
        state = command.state
    return (time.perf_counter() - start) / CALLS * 1e6


def time_sail_law() -> float:
    params = ControlParams()
    start = time.perf_counter()
    for i in range(CALLS):
        sail_reference_rad(
            apparent_wind_angle_rad=0.5 + 0.001 * (i % 100),
            apparent_wind_speed_m_s=5.0,
            sail_stretching=0.961,
            params=params,
        )
    return (time.perf_counter() - start) / CALLS * 1e6


def closed_loop_rtf(model: BoatModel, twa_deg: float, duration_s: float) -> tuple[float, float]:
    loop = ClosedLoop(model, wind_xy_m_s=wind_for(twa_rad=math.radians(twa_deg), tws_m_s=5.0))
    state = loop.initial(start_state(speed_m_s=0.5, sail_rad=0.8))
    start = time.perf_counter()
    trajectory = loop.run(state, duration_s=duration_s, heading_ref_rad=0.0)
    elapsed = time.perf_counter() - start
    final = trajectory.states[-1]
    return duration_s / elapsed, math.hypot(final[S.SURGE], final[S.SWAY])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds per closed-loop case")
    args = parser.parse_args()
    model = BoatModel()
    print(f"machine: {platform.machine()}, Python {platform.python_version()}, one core; model backend {model.backend}")
    print(f"heading controller update: {time_heading_update():.2f} us per call")
    print(f"sail law:                  {time_sail_law():.2f} us per call")
    for name, twa in (("beam reach", 90.0), ("close reach", 55.0)):
        rtf, speed = closed_loop_rtf(model, twa, args.duration)
        print(
            f"closed loop, {name:<11} ({args.duration:g} s, control 0.1 s): {rtf:,.0f}x real time, "
            f"final speed {speed:.3f} m/s"
        )


if __name__ == "__main__":
    main()
