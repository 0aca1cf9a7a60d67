"""The vehicle's side of the simulator link as pure pieces: sensor messages -> one
SensorFrame, a step's output -> one HIL_ACTUATOR_CONTROLS command. The process
(autopilot.process) and the scenario runner's in-process backend use the same."""

from __future__ import annotations

from typing import Any

from autopilot.core import SensorFrame, StepOutput
from sailcommon.ais import AisReport, decode_ais_vessel
from sailcommon.boat import BoatParams
from sailcommon.simlink import (
    AWA_NAME,
    AWS_NAME,
    ActuatorCommand,
    ApparentWind,
    decode_attitude,
    decode_battery,
    decode_gps,
    decode_named_value,
    rudder_norm_from_angle,
    sail_norm_from_angle,
)

__all__ = ["FrameAssembler", "actuator_command"]


MAX_AIS_PER_FRAME = 256
"""AIS reports a frame carries (a flood beyond this is counted, not kept)"""


class FrameAssembler:
    """Collects a frame's GPS and wind readings and AIS reports; the ATTITUDE message closes the frame."""

    def __init__(self) -> None:
        self._parts: dict[str, Any] = {}
        self._ais: list[AisReport | str] = []

    def add_ais(self, report: AisReport | str) -> None:
        """An AIS report from another source (AIVDM) for the next frame."""
        if len(self._ais) < MAX_AIS_PER_FRAME:
            self._ais.append(report)
        elif len(self._ais) == MAX_AIS_PER_FRAME:
            self._ais.append("over 256 AIS reports in one frame")
        else:  # the reason is in the list once; the rest are dropped uncounted beyond it
            pass

    def add(self, message: Any) -> SensorFrame | None:
        """-> the SensorFrame this message completes, or None."""
        kind = message.get_type()
        if kind == "HIL_GPS":
            self._parts["gps"] = decode_gps(message)
        elif kind == "NAMED_VALUE_FLOAT":
            name, time_usec, value = decode_named_value(message)
            if name == AWA_NAME:
                self._parts["awa"] = (time_usec, value)
            elif name == AWS_NAME:
                self._parts["aws"] = (time_usec, value)
        elif kind == "BATTERY_STATUS":
            self._parts["battery"] = decode_battery(message)
        elif kind == "AIS_VESSEL":
            self.add_ais(decode_ais_vessel(message))
        elif kind == "ATTITUDE":
            parts, self._parts = self._parts, {}
            ais, self._ais = tuple(self._ais), []
            wind = None
            if "awa" in parts and "aws" in parts and parts["awa"][0] == parts["aws"][0]:
                wind = ApparentWind(time_usec=parts["awa"][0], awa_cw_rad=parts["awa"][1], aws_m_s=parts["aws"][1])
            return SensorFrame(
                attitude=decode_attitude(message),
                gps=parts.get("gps"),
                wind=wind,
                battery=parts.get("battery"),
                ais=ais,
            )
        return None


def actuator_command(
    output: StepOutput | None,
    *,
    time_usec: int,
    boat: BoatParams,
    idle_sail_rad: float,
    lockstep: bool,
    armed: bool,
) -> ActuatorCommand:
    """The answer to one frame; before the first step, rudder centred and the sail at idle_sail_rad."""
    rudder = output.rudder_rad if output else 0.0
    sail = output.sail_rad if output else idle_sail_rad
    return ActuatorCommand(
        time_usec=time_usec,
        rudder_norm=rudder_norm_from_angle(rudder, rudder_max_angle_rad=boat.rudder_max_angle_rad),
        sail_norm=sail_norm_from_angle(sail, sail_max_angle_rad=boat.sail_max_angle_rad),
        lockstep=lockstep,
        armed=armed,
    )
