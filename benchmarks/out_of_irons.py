"""Out of irons, measured: a boat exactly head to wind (and 3 deg off it) in flat water, 5 m/s of true
wind, at rest or drifting astern, the heading controller asked for a close-hauled course (45 deg off the
wind, the wind on the port bow: a bear-away to starboard). How long until it is sailing: surge >= 50 % of
the polar's speed at 45 deg TWA (0.695 m/s at 5 m/s, so 0.348 m/s) with the heading within 20 deg of the
close-hauled course.

    python benchmarks/out_of_irons.py [--duration-s 200] [--twa-deg 0 3] [--sternway-m-s 0 0.3]
                                      [--threshold-m-s 0.05]

Four ways for each start: the boat's `rudder_flow_sign` off (the reference's rudder, which pushes as if
the water came from ahead) or on (docs/boat-model.md, "The rudder's force follows the flow over it"), and
the helm's reversal off or on (`ControlParams.astern_reversal`: the controller negates its rudder command
while the boat makes sternway, what a sailor does going astern). Printed for each: when
it is sailing, how far the bow swung until then (about -60 deg: the short way, to starboard; about +300
deg: the long way round, through the other tack), the most sternway, and the integrator's trial sub-steps
per 0.1 s control interval (a crawl would show there). About 5 s on one core.

The loop is runner.closed_loop.ClosedLoop (the autopilot's heading controller and sail law); the model
counts its integrator's sub-steps (`CountingModel`). docs/boat-model.md has the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import numpy as np

from autopilot.control.params import ControlParams
from autopilot.polar import reference_polar
from runner.closed_loop import ClosedLoop, start_state
from sailcommon import state as S
from sailcommon.angles import wrap_pi
from sailcommon.boat import BoatParams, reference_boat_params
from sitl.model import BoatModel, StepResult

TWS_M_S = 5.0
CLOSE_HAULED_TWA_RAD = math.radians(45.0)
SAILING_FRACTION = 0.5
HEADING_TOLERANCE_RAD = math.radians(20.0)


class CountingModel(BoatModel):
    """The boat model, counting the integrator's trial sub-steps per control interval."""

    def __init__(self, params: BoatParams) -> None:
        super().__init__(params)
        self.substeps = 0
        self.intervals = 0

    def advance(self, t_s: float, state: Any, dt_s: float, **kwargs: Any) -> StepResult:
        result = super().advance(t_s, state, dt_s, **kwargs)
        self.substeps += result.substeps + result.rejected
        self.intervals += 1
        return result


@dataclasses.dataclass(frozen=True)
class Outcome:
    sailing_s: float
    """first time the boat is sailing (inf: not within the run)"""
    turned_deg: float
    """how far the bow swung (signed, + to port) from the start until then: -45 is the short way round"""
    min_surge_m_s: float
    """the most sternway it made"""
    substeps_per_interval: float
    """trial sub-steps (accepted and rejected) per 0.1 s control interval"""


def out_of_irons(
    model: CountingModel, *, control: ControlParams, twa_deg: float, sternway_m_s: float, duration_s: float
) -> Outcome:
    """From the true wind twa_deg off the port bow, at rest or making sternway, steer for 45 deg off the wind
    on the port bow (a bear-away of 45 - twa_deg to starboard)."""
    wind_xy = (-TWS_M_S, 0.0)  # blowing toward West: the wind comes from yaw 0
    yaw0 = -math.radians(twa_deg)  # bow twa_deg to starboard of the wind: the wind on the port bow
    heading_ref = -CLOSE_HAULED_TWA_RAD
    target = SAILING_FRACTION * reference_polar().boat_speed_m_s(twa_rad=CLOSE_HAULED_TWA_RAD, tws_m_s=TWS_M_S)
    loop = ClosedLoop(model, wind_xy_m_s=wind_xy, control=control)
    model.substeps = model.intervals = 0
    start = start_state(yaw_rad=yaw0, speed_m_s=-sternway_m_s)
    trajectory = loop.run(loop.initial(start), duration_s=duration_s, heading_ref_rad=heading_ref)
    surge = trajectory.states[:, S.SURGE]
    yaw = np.unwrap(trajectory.states[:, S.YAW])
    heading_error = np.array([abs(wrap_pi(value - heading_ref)) for value in yaw])
    sailing = np.flatnonzero((surge >= target) & (heading_error <= HEADING_TOLERANCE_RAD))
    end = int(sailing[0]) if sailing.size else len(surge) - 1
    return Outcome(
        sailing_s=float(trajectory.t_s[end]) if sailing.size else math.inf,
        turned_deg=math.degrees(yaw[end] - yaw[0]),
        min_surge_m_s=float(surge[: end + 1].min()),
        substeps_per_interval=model.substeps / max(model.intervals, 1),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration-s", type=float, default=200.0, help="length of each run, s (default 200)")
    parser.add_argument(
        "--twa-deg", type=float, nargs="+", default=[0.0, 3.0], help="start angles off the wind, deg (default 0 3)"
    )
    parser.add_argument(
        "--sternway-m-s",
        type=float,
        nargs="+",
        default=[0.0, 0.3],
        help="speeds astern at the start, m/s (default 0 0.3: at rest, and drifting back as after a failed tack)",
    )
    parser.add_argument(
        "--threshold-m-s",
        type=float,
        default=ControlParams().astern_threshold_m_s,
        help="sternway beyond which the helm reverses the rudder, m/s (default: ControlParams' %(default)g)",
    )
    args = parser.parse_args()
    target = SAILING_FRACTION * reference_polar().boat_speed_m_s(twa_rad=CLOSE_HAULED_TWA_RAD, tws_m_s=TWS_M_S)
    print(
        f"{TWS_M_S:g} m/s true wind, flat water; sailing = surge >= {target:.3f} m/s "
        f"({SAILING_FRACTION:.0%} of the polar at 45 deg) within {math.degrees(HEADING_TOLERANCE_RAD):g} deg "
        f"of the close-hauled course; helm reversal below -{args.threshold_m_s:g} m/s of surge"
    )
    print(
        f"{'start':>8} {'sternway':>9} {'rudder_flow_sign':>16} {'helm reversal':>13} {'sailing at':>10} "
        f"{'turned':>8} {'min surge':>10} {'substeps/0.1 s':>14}"
    )
    base = reference_boat_params()
    models = {flow_sign: CountingModel(base.replace(rudder_flow_sign=flow_sign)) for flow_sign in (0.0, 1.0)}
    controls = {
        reverse: ControlParams(astern_reversal=float(reverse), astern_threshold_m_s=args.threshold_m_s)
        for reverse in (False, True)
    }
    for sternway in args.sternway_m_s:
        for twa_deg in args.twa_deg:
            for flow_sign, model in models.items():
                for reverse, control in controls.items():
                    outcome = out_of_irons(
                        model, control=control, twa_deg=twa_deg, sternway_m_s=sternway, duration_s=args.duration_s
                    )
                    sailing = (
                        f"{outcome.sailing_s:.1f} s" if math.isfinite(outcome.sailing_s) else f"> {args.duration_s:g} s"
                    )
                    print(
                        f"{twa_deg:>4g} deg {sternway:>5g} m/s {'on' if flow_sign else 'off':>16} "
                        f"{'on' if reverse else 'off':>13} {sailing:>10} {outcome.turned_deg:>6.0f} deg "
                        f"{outcome.min_surge_m_s:>6.3f} m/s {outcome.substeps_per_interval:>14.2f}",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
