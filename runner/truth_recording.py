"""The simulator's truth beside the vehicle's belief, for the runs the scenario runner starts: the
true pose, true wind and actuator angles of every frame (sitl's truth log) into a recording with the
vehicle's recording id, so the viewer shows both in one map (world/map/truth/...) and in the same
plots (truth/<name>)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from sailcommon.frames import compass_rad, wind_from_compass, yaw_ned_from_enu
from sailcommon.recording import Recorder
from sailcommon.simlink import TRUTH_FIELDS

__all__ = ["TruthRecorder", "truth_series"]

_INDEX = {name: index for index, name in enumerate(TRUTH_FIELDS)}


class TruthRecorder:
    """Truth rows (sailcommon.simlink.TRUTH_FIELDS) into a recording. offset_xy_m: the simulator's home in
    the vehicle's local frame (its origin is its first GPS fix)."""

    def __init__(self, recorder: Recorder, *, offset_xy_m: tuple[float, float]) -> None:
        self.recorder = recorder
        self.offset_xy_m = offset_xy_m
        self.frames = 0

    def record(self, t_s: float, values: Sequence[float]) -> None:
        def value(name: str) -> float:
            return float(values[_INDEX[name]])

        x, y = value("pos_x") + self.offset_xy_m[0], value("pos_y") + self.offset_xy_m[1]
        wind = (value("wind_x"), value("wind_y"))
        self.recorder.sample(
            t_s,
            x_m=x,
            y_m=y,
            yaw_rad=value("yaw"),
            true_wind_xy_m_s=wind,
            series=truth_series(
                yaw_rad=value("yaw"),
                surge_m_s=value("vel_x"),
                sway_m_s=value("vel_y"),
                roll_rad=value("roll"),
                rudder_rad=value("rudder"),
                sail_rad=value("sail"),
                wind_xy_m_s=wind,
            ),
        )
        self.frames += 1

    def close(self) -> None:
        self.recorder.close()


def truth_series(
    *,
    yaw_rad: float,
    surge_m_s: float,
    sway_m_s: float,
    roll_rad: float,
    rudder_rad: float,
    sail_rad: float,
    wind_xy_m_s: tuple[float, float],
) -> dict[str, float]:
    """The truth's plot values (sailcommon.recording.PLOTS' truth/<name>), as a person reads them: the heading
    clockwise from North, the wind where it comes from."""
    speed, from_rad = wind_from_compass(wind_xy_m_s)
    return {
        "truth/heading_deg": math.degrees(compass_rad(yaw_ned_from_enu(yaw_rad))),
        "truth/speed_m_s": math.hypot(surge_m_s, sway_m_s),
        "truth/heel_deg": math.degrees(roll_rad),
        "truth/rudder_deg": math.degrees(rudder_rad),
        "truth/sail_deg": math.degrees(sail_rad),
        "truth/true_wind_speed_m_s": speed,
        "truth/true_wind_from_deg": math.degrees(from_rad),
    }
