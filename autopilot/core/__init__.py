"""The vehicle's core: modes, arming, mission progress, guidance, control, failsafes.

A pure step function of (vehicle state, one sensor frame, parameters, link
status) -> (vehicle state, actuator commands and events), and pure request
handlers for what a ground station asks (arm, mode, mission, fence, target).
It runs on sensor time only. The vehicle's tick (`autopilot.vehicle`) wraps it
for the MAVLink process (`autopilot.process`) and the in-process backend alike.

One module a concept, the step a short pipeline of them (`autopilot.core.step`):
`state` (what is kept and exchanged), `requests` (the ground station's),
`estimating`, `failsafes`, `navigator`, `arbitration` (guidance, `plans`, the
safety layer on `fence_geometry`), `manoeuvres` and `inner_loop`.

Modes (ArduPilot Rover numbers, so MAVProxy and QGroundControl name them):
HOLD 4 (sail eased, rudder centred), LOITER 5 (sail a short reach back and
forth across the wind around a point: a sailboat cannot stop), AUTO 10 (fly
the mission), RTL 11 (back to the launch point, then loiter), GUIDED 15 (go
to the point sent by the ground station, then loiter).
"""

from autopilot.core.arbitration import FENCE_GUARD_CLEAR_S, PLAN_CHECK_MIN_S
from autopilot.core.fence_geometry import INCLUSION_CIRCLE_SIDES, fence_obstacles
from autopilot.core.plans import previous_plan, set_plan
from autopilot.core.requests import (
    commit_plan,
    prearm_failures,
    request_arm,
    request_mode,
    set_current,
    set_fence,
    set_guided_target,
    set_mission,
    set_speed_cap,
)
from autopilot.core.state import Event, SensorFrame, StepOutput, VehicleState
from autopilot.core.step import step
from sailcommon.gcslink import Mode

__all__ = [
    "Mode",
    "SensorFrame",
    "VehicleState",
    "StepOutput",
    "Event",
    "step",
    "prearm_failures",
    "request_arm",
    "request_mode",
    "set_mission",
    "set_fence",
    "commit_plan",
    "set_current",
    "set_guided_target",
    "set_speed_cap",
    "set_plan",
    "previous_plan",
    "fence_obstacles",
    "INCLUSION_CIRCLE_SIDES",
    "FENCE_GUARD_CLEAR_S",
    "PLAN_CHECK_MIN_S",
]
