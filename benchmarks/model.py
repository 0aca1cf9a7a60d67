"""Real-time factor of the boat physics alone: simulated seconds per wall second.

    python benchmarks/model.py [--duration 600] [--backend auto|jit|vm] [--no-baseline]

600 s at 5 m/s true wind on a beam reach and a close reach, stepped in 0.1 s
control intervals with BoatModel.advance (adaptive Dormand-Prince 5(4),
default tolerances). A PD helm holds the course so the boat really sails the
point of sail; its cost is outside the timed figure ("physics") and inside
the "loop" figure. The baseline is the original implementation's way, the
same equations in scalar Python floats integrated by scipy's RK45, over a
shorter run.
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp

from sailcommon import state as S
from sailcommon.boat import reference_boat_params
from sitl.dynamics import FLOAT_OPS, DerivedConstants, boat_derivatives
from sitl.model import BoatModel

TRUE_WIND_SPEED_M_S = 5.0
DT_S = 0.1
CASES = {"beam reach": (math.radians(90.0), 0.9), "close reach": (math.radians(55.0), 0.45)}


def wind_for(true_wind_angle_rad: float) -> tuple[float, float]:
    """Wind vector (blowing toward) for a boat heading yaw 0 with the wind on the port bow at this angle."""
    toward = true_wind_angle_rad + math.pi
    return TRUE_WIND_SPEED_M_S * math.cos(toward), TRUE_WIND_SPEED_M_S * math.sin(toward)


def helm(state: np.ndarray) -> float:
    return float(np.clip(2.0 * math.remainder(state[S.YAW], 2 * math.pi) + 10.0 * state[S.YAW_RATE], -0.26, 0.26))


def start_state(sail_rad: float) -> np.ndarray:
    state = np.zeros(14)
    state[S.SURGE] = 0.5
    state[S.SAIL] = sail_rad
    return state


def run_compiled(model: BoatModel, wind: tuple[float, float], sail_rad: float, duration_s: float) -> dict:
    state = start_state(sail_rad)
    result = None
    physics_s = 0.0
    substeps = 0
    loop_start = time.perf_counter()
    for i in range(int(round(duration_s / DT_S))):
        rudder = helm(state)
        start = time.perf_counter()
        result = model.advance(
            i * DT_S,
            state,
            DT_S,
            rudder_ref_rad=rudder,
            sail_ref_rad=sail_rad,
            wind_xy_m_s=wind,
            boom_side=None if result is None else result.boom_side,
            first_step_s=None if result is None else result.next_step_s,
        )
        physics_s += time.perf_counter() - start
        state = result.state
        substeps += result.substeps
    loop_s = time.perf_counter() - loop_start
    return {
        "physics_rtf": duration_s / physics_s,
        "loop_rtf": duration_s / loop_s,
        "substeps": substeps,
        "speed_m_s": math.hypot(state[S.SURGE], state[S.SWAY]),
        "yaw_deg": math.degrees(state[S.YAW]),
    }


def run_scalar_python(wind: tuple[float, float], sail_rad: float, duration_s: float) -> float:
    params = reference_boat_params()
    constants = DerivedConstants.of(params)
    state = start_state(sail_rad)
    physics_s = 0.0
    for i in range(int(round(duration_s / DT_S))):
        rudder = helm(state)

        def rhs(t, x, rudder=rudder):
            return boat_derivatives(
                FLOAT_OPS,
                params,
                constants,
                t=t,
                state=x,
                rudder_ref=rudder,
                sail_ref=sail_rad,
                wind_x=wind[0],
                wind_y=wind[1],
                wave_length=50.0,
                wave_direction=0.0,
                wave_amplitude=0.0,
                boom_side=0,
            )

        start = time.perf_counter()
        solution = solve_ivp(rhs, (i * DT_S, (i + 1) * DT_S), state, method="RK45", rtol=1e-6, atol=1e-8)
        physics_s += time.perf_counter() - start
        state = solution.y[:, -1]
    return duration_s / physics_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds per case (default 600)")
    parser.add_argument("--backend", choices=["auto", "jit", "vm"], default="auto")
    parser.add_argument(
        "--baseline-duration",
        type=float,
        default=30.0,
        help="simulated seconds for the scalar-Python baseline (default 30)",
    )
    parser.add_argument("--no-baseline", action="store_true", help="skip the scalar-Python baseline")
    args = parser.parse_args()

    start = time.perf_counter()
    model = BoatModel(backend=args.backend)
    build_s = time.perf_counter() - start
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, one core")
    print(
        f"model backend: {model.backend} (built in {build_s:.2f} s); {args.duration:g} s per case, "
        f"{DT_S} s control interval, true wind {TRUE_WIND_SPEED_M_S} m/s"
    )
    print(
        f"{'case':<12} {'physics RTF':>12} {'loop RTF':>10} {'substeps':>9} {'speed m/s':>10} {'yaw deg':>8}"
        + ("" if args.no_baseline else f" {'scalar-Python RK45 RTF':>23}")
    )
    for name, (twa_rad, sail_rad) in CASES.items():
        wind = wind_for(twa_rad)
        figures = run_compiled(model, wind, sail_rad, args.duration)
        line = (
            f"{name:<12} {figures['physics_rtf']:>11.0f}x {figures['loop_rtf']:>9.0f}x {figures['substeps']:>9d} "
            f"{figures['speed_m_s']:>10.3f} {figures['yaw_deg']:>8.2f}"
        )
        if not args.no_baseline:
            line += f" {run_scalar_python(wind, sail_rad, args.baseline_duration):>22.0f}x"
        print(line, flush=True)


if __name__ == "__main__":
    main()
