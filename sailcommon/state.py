"""The 14-state vector of the boat model (docs/boat-model.md), one named view for every program: indices
by name, and the names in order (the simulator's truth log and stream use them as field names).

Frames as the model's: position and velocity ENU-ish local (x East, y North, z up), attitude roll, pitch,
yaw (FLU body in ENU), body velocities surge / sway / heave and body rates, the rudder and sail angles.
"""

from __future__ import annotations

__all__ = [
    "POS_X",
    "POS_Y",
    "POS_Z",
    "ROLL",
    "PITCH",
    "YAW",
    "SURGE",
    "SWAY",
    "HEAVE",
    "ROLL_RATE",
    "PITCH_RATE",
    "YAW_RATE",
    "RUDDER",
    "SAIL",
    "STATE_NAMES",
    "STATE_SIZE",
]

POS_X, POS_Y, POS_Z = 0, 1, 2
"""m, local: x East, y North, z up"""
ROLL, PITCH, YAW = 3, 4, 5
"""rad, FLU body in ENU (yaw counter-clockwise from East)"""
SURGE, SWAY, HEAVE = 6, 7, 8
"""m/s, body axes (the truth log's vel_x, vel_y, vel_z)"""
ROLL_RATE, PITCH_RATE, YAW_RATE = 9, 10, 11
"""rad/s, body axes"""
RUDDER, SAIL = 12, 13
"""rad: the rudder's and the sail's angles (states: their servos lag the commands)"""

STATE_NAMES = (
    "pos_x",
    "pos_y",
    "pos_z",
    "roll",
    "pitch",
    "yaw",
    "vel_x",
    "vel_y",
    "vel_z",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "rudder",
    "sail",
)
STATE_SIZE = len(STATE_NAMES)
