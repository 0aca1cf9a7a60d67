"""Out of irons, measured: a boat exactly head to wind (and 3 deg off it) in flat water, 5 m/s of true
wind, at rest or drifting astern, the heading controller asked for a close-hauled course (45 deg off the
wind, the wind on the port bow: a bear-away to starboard). How long until it is sailing: surge >= 50 % of
the polar's speed at 45 deg TWA (0.695 m/s at 5 m/s, so 0.348 m/s) with the heading within 20 deg of the
close-hauled course.

    python benchmarks/out_of_irons.py [--duration-s 200] [--twa-deg 0 3] [--sternway-m-s 0 0.3]
                                      [--threshold-m-s 0.05]

Four ways for each start: the boat's `rudder_flow_sign` off (the reference's rudder, which pushes as if
the water came from ahead) or on (docs/boat-model.md, "The rudder's force follows the flow over it"), and
the helm's reversal off or on: with it on, the rudder reference the controller commands is negated while
the boat makes sternway (`astern_rudder` below, what a sailor does going astern). Printed for each: when
it is sailing, how far the bow swung until then (about -60 deg: the short way, to starboard; about +300
deg: the long way round, through the other tack), the most sternway, and the integrator's trial sub-steps
per 0.1 s control interval (a crawl would show there). About 5 s on one core.

The loop is runner.closed_loop.ClosedLoop unchanged (the autopilot's heading controller and sail law);
the reversal sits between the controller and the rudder servo (`ReversingHelm`, a BoatModel whose
`advance` applies `astern_rudder` to the reference it is given, from the speed and drift angle the loop
gives the controller), so no controller code is touched. docs/boat-model.md has the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import numpy as np

from autopilot.polar import reference_polar
from runner.closed_loop import ClosedLoop, start_state
from sailcommon.angles import wrap_pi
from sailcommon.boat import BoatParams, reference_boat_params
from sitl.model import BoatModel, StepResult

TWS_M_S = 5.0
CLOSE_HAULED_TWA_RAD = math.radians(45.0)
SAILING_FRACTION = 0.5
HEADING_TOLERANCE_RAD = math.radians(20.0)
ASTERN_THRESHOLD_M_S = 0.05
"""Less sternway than this (m/s) does not reverse the rudder: near u = 0 the blade has no grip either way,
and an estimated surge is noisy there (GPS speed: about 5 cm/s)."""


def astern_rudder(rudder_rad: float, *, speed_m_s: float, drift_rad: float, threshold_m_s: float) -> float:
    """The rudder for the water's direction over the blade: the law's output, reversed while making sternway.

    Going astern the water meets the blade from behind and a rudder turns the boat the other way
    (docs/boat-model.md); negating the law's whole output (P, I and D alike) keeps the sign of its loop.
    The surge is speed cos(drift): the drift angle atan2(v, u) is beyond +-90 deg going astern.
    """
    return -rudder_rad if speed_m_s * math.cos(drift_rad) < -threshold_m_s else rudder_rad


class ReversingHelm(BoatModel):
    """The boat model behind a helm that applies `astern_rudder` to every rudder reference it is given."""

    def __init__(self, params: BoatParams, *, reverse: bool, threshold_m_s: float = ASTERN_THRESHOLD_M_S) -> None:
        super().__init__(params)
        self.reverse = reverse
        self.threshold_m_s = threshold_m_s
        self.substeps = 0
        self.intervals = 0

    def advance(self, t_s: float, state: Any, dt_s: float, *, rudder_ref_rad: float, **kwargs: Any) -> StepResult:
        if self.reverse:
            u, v = float(state[6]), float(state[7])
            rudder_ref_rad = astern_rudder(
                rudder_ref_rad, speed_m_s=math.hypot(u, v), drift_rad=math.atan2(v, u), threshold_m_s=self.threshold_m_s
            )
        result = super().advance(t_s, state, dt_s, rudder_ref_rad=rudder_ref_rad, **kwargs)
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


def out_of_irons(model: ReversingHelm, *, twa_deg: float, sternway_m_s: float, duration_s: float) -> Outcome:
    """From the true wind twa_deg off the port bow, at rest or making sternway, steer for 45 deg off the wind
    on the port bow (a bear-away of 45 - twa_deg to starboard)."""
    wind_xy = (-TWS_M_S, 0.0)  # blowing toward West: the wind comes from yaw 0
    yaw0 = -math.radians(twa_deg)  # bow twa_deg to starboard of the wind: the wind on the port bow
    heading_ref = -CLOSE_HAULED_TWA_RAD
    target = SAILING_FRACTION * reference_polar().boat_speed_m_s(twa_rad=CLOSE_HAULED_TWA_RAD, tws_m_s=TWS_M_S)
    loop = ClosedLoop(model, wind_xy_m_s=wind_xy)
    model.substeps = model.intervals = 0
    start = start_state(yaw_rad=yaw0, speed_m_s=-sternway_m_s)
    trajectory = loop.run(loop.initial(start), duration_s=duration_s, heading_ref_rad=heading_ref)
    surge = trajectory.states[:, 6]
    yaw = np.unwrap(trajectory.states[:, 5])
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
        default=ASTERN_THRESHOLD_M_S,
        help=f"sternway beyond which the helm reverses the rudder, m/s (default {ASTERN_THRESHOLD_M_S:g})",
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
    models = {
        (flow_sign, reverse): ReversingHelm(
            base.replace(rudder_flow_sign=flow_sign), reverse=reverse, threshold_m_s=args.threshold_m_s
        )
        for flow_sign in (0.0, 1.0)
        for reverse in (False, True)
    }
    for sternway in args.sternway_m_s:
        for twa_deg in args.twa_deg:
            for (flow_sign, reverse), model in models.items():
                outcome = out_of_irons(model, twa_deg=twa_deg, sternway_m_s=sternway, duration_s=args.duration_s)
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
