"""The MAVLink parameter protocol, vehicle side, as a pure handler.

PARAM_REQUEST_LIST -> every PARAM_VALUE; PARAM_REQUEST_READ (by index, or by
name when the index is -1) -> one PARAM_VALUE; PARAM_SET -> the value now in
force, as PARAM_VALUE: the new one, or the old one with a STATUSTEXT saying
why the new one was refused (outside its rule, or a heading controller that
cannot be designed with it). Whole-number parameters (enums, bitmasks) are
INT32 on the wire and the rest REAL32 (ParameterTable.mavlink_type), every
value C-cast into the float field as ArduPilot sends it; a PARAM_SET is read
the same way whatever type it names. A value read back is accepted when
written (the rules compare at float32 precision).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.control.heading import HeadingGains, design_heading_gains
from autopilot.outgoing import Outgoing, text
from autopilot.params import ParameterTable
from sailcommon.boat import BoatParams
from sailcommon.gcslink import param_id_text, unknown_parameter_text
from sailcommon.mavlink_setup import mavlink
from sailcommon.params import ParamsError

__all__ = ["PARAM_MESSAGES", "ParamOutcome", "handle_param"]

M = mavlink
PARAM_MESSAGES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class ParamOutcome:
    params: ParameterTable
    gains: HeadingGains | None = None
    """the heading controller designed for the new parameters, when they changed"""
    replies: tuple[Outgoing, ...] = ()

    @property
    def changed(self) -> bool:
        return self.gains is not None


def handle_param(
    message: mavlink.MAVLink_message, params: ParameterTable, *, boat: BoatParams, link: mavlink.MAVLink
) -> ParamOutcome:
    names = ParameterTable.names()
    peer = (message.get_srcSystem(), message.get_srcComponent())
    kind = message.get_type()
    if kind == "PARAM_REQUEST_LIST":
        return ParamOutcome(params=params, replies=tuple(_value(link, params, name, peer) for name in names))
    if kind == "PARAM_REQUEST_READ":
        index = int(message.param_index)
        name = names[index] if 0 <= index < len(names) else param_id_text(message.param_id)
        if name not in names:
            return ParamOutcome(params=params, replies=(text(unknown_parameter_text(name)),))
        return ParamOutcome(params=params, replies=(_value(link, params, name, peer),))
    if kind == "PARAM_SET":
        name, new_value = param_id_text(message.param_id), float(message.param_value)
        if name not in names:
            return ParamOutcome(params=params, replies=(text(unknown_parameter_text(name)),))
        try:
            table = params.with_value(name, new_value)
            gains = design_heading_gains(boat, table.control)
        except ParamsError as err:
            refusal = f"Parameter refused: {err}"
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:  # the heading controller's design
            shown = f"{new_value:g}" if math.isfinite(new_value) else repr(new_value)
            refusal = f"Parameter refused: {name} = {shown} gives no controller: {err}"
        else:
            return ParamOutcome(params=table, gains=gains, replies=(_value(link, table, name, peer),))
        return ParamOutcome(params=params, replies=(text(refusal), _value(link, params, name, peer)))
    return ParamOutcome(params=params)


def _value(link: mavlink.MAVLink, params: ParameterTable, name: str, peer: tuple[int, int]) -> Outgoing:
    names = ParameterTable.names()
    encoded = link.param_value_encode(
        name.encode(), params.get(name), ParameterTable.mavlink_type(name), len(names), names.index(name)
    )
    return Outgoing(encoded, peer)
