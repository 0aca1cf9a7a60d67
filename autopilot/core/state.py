"""What the vehicle core keeps between frames, and what a frame gives and takes."""

from __future__ import annotations

import dataclasses
import math

from autopilot.colregs import Encounter
from autopilot.control.heading import HeadingControllerState
from autopilot.envelope import EnvelopeState
from autopilot.estimation import Estimate
from autopilot.guidance import GuidanceState
from autopilot.mission import Fence, LocalFence, MissionItem
from autopilot.planner.problem import Plan, PlanRequest
from autopilot.traffic import Traffic
from sailcommon.ais import AisReport
from sailcommon.gcslink import Mode
from sailcommon.records import replacer
from sailcommon.simlink import ApparentWind, Attitude, BatteryReading, GpsFix

__all__ = ["SensorFrame", "Event", "VehicleState", "StepOutput", "replace_state"]


@dataclasses.dataclass(frozen=True, slots=True)
class SensorFrame:
    attitude: Attitude
    gps: GpsFix | None = None
    wind: ApparentWind | None = None
    battery: BatteryReading | None = None
    ais: tuple[AisReport | str, ...] = ()
    """AIS reports heard since the last frame (a str: one the link could not take, with its reason)"""

    @property
    def time_s(self) -> float:
        return self.attitude.time_usec * 1e-6


@dataclasses.dataclass(frozen=True, slots=True)
class Event:
    severity: int
    text: str


@dataclasses.dataclass(frozen=True, slots=True)
class VehicleState:
    mode: Mode = Mode.HOLD
    armed: bool = False
    flights: int = 0
    """arms since start-up (FLIGHT_INFORMATION's flight_uuid)"""
    estimate: Estimate = Estimate()
    controller: HeadingControllerState = HeadingControllerState()
    sail_ref_rad: float = math.pi / 2
    next_sail_update_s: float = 0.0
    speed_cap_m_s: float | None = None
    """the speed cap DO_CHANGE_SPEED set (None: none; the sail law's full trim)"""
    sail_power: float = 1.0
    """the fraction of the trim's drive the speed cap leaves (autopilot.control.sail_law.depowered_sail_rad)"""
    heading_updated_s: float | None = None
    """sensor time of the last heading-controller update (None: the next frame updates it)"""
    last_frame_s: float | None = None
    mission: tuple[MissionItem, ...] = ()
    fence: Fence = Fence()
    fence_local: LocalFence | None = None
    current_seq: int = 1
    leg_start_xy: tuple[float, float] | None = None
    guidance: GuidanceState = GuidanceState()
    home_xy: tuple[float, float] | None = None
    guided_target_deg: tuple[float, float] | None = None
    loiter_center_xy: tuple[float, float] | None = None
    loiter_leg: int = 1
    hold_until_s: float | None = None
    mission_complete: bool = False
    failsafe: str | None = None
    fence_breach: str | None = None
    gcs_lost: bool = False
    course_ref_rad: float | None = None
    target_xy: tuple[float, float] | None = None
    plan: Plan | None = None
    plan_t_s: float = 0.0
    plan_target_xy: tuple[float, float] | None = None
    plan_requested_s: float | None = None
    planner_fallback: bool = False
    fence_guard_s: float | None = None
    """when the baseline course was last turned away from a fence (None: clear for FENCE_GUARD_CLEAR_S)"""
    course_side: int = 0
    """the side of the wind the commanded course last held (sailcommon.manoeuvres.wind_side; 0: none yet)"""
    committed_course_rad: float | None = None
    """the last commanded course that held a side: a change of side is a tack or a gybe from it"""
    envelope: EnvelopeState = EnvelopeState()
    """the sea's motion and the courses held, measured from the frames (autopilot.envelope)"""
    held_bins: tuple[bool, ...] | str | None = None
    """the helm envelope of the last plan taken, "relaxed" when it used the whole polar (reported on change)"""
    traffic: Traffic = Traffic()
    """the other vessels heard on AIS (autopilot.traffic)"""
    encounters: tuple[Encounter, ...] = ()
    """the vessels with a risk of collision, and the vehicle's part toward each (autopilot.colregs)"""
    traffic_guard_s: float | None = None
    """when the safety layer last turned a course away from a vessel (None: clear)"""


replace_state = replacer(VehicleState)
"""dataclasses.replace for the vehicle state, for the copies every frame makes (sailcommon.records)"""


@dataclasses.dataclass(frozen=True, slots=True)
class StepOutput:
    rudder_rad: float
    sail_rad: float
    events: tuple[Event, ...] = ()
    reached_seq: tuple[int, ...] = ()
    distance_m: float = 0.0
    bearing_rad: float = 0.0
    cross_track_m: float = 0.0
    plan_request: PlanRequest | None = None
    """set when the planner should produce a new plan now (give it to set_plan)"""
