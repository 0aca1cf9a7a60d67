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

__all__ = ["TruthRecorder"]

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
        speed, from_rad = wind_from_compass(wind)
        self.recorder.sample(
            t_s,
            x_m=x,
            y_m=y,
            yaw_rad=value("yaw"),
            true_wind_xy_m_s=wind,
            series={
                "truth/heading_deg": math.degrees(compass_rad(yaw_ned_from_enu(value("yaw")))),
                "truth/speed_m_s": math.hypot(value("vel_x"), value("vel_y")),
                "truth/heel_deg": math.degrees(value("roll")),
                "truth/rudder_deg": math.degrees(value("rudder")),
                "truth/sail_deg": math.degrees(value("sail")),
                "truth/true_wind_speed_m_s": speed,
                "truth/true_wind_from_deg": math.degrees(from_rad),
            },
        )
        self.frames += 1

    def close(self) -> None:
        self.recorder.close()
