"""What each end of the simulator link receives, without the wire (sailcommon.simlink.received_*), is bit
for bit what it decodes from the other's encoded message: the in-process backend relies on it to sail the
same race as the processes (issue 23)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.sim_io import FrameAssembler
from sailcommon.mavlink_setup import new_link, pack
from sailcommon.simlink import (
    SIM_COMPONENT_ID,
    SIM_SYSTEM_ID,
    ActuatorCommand,
    ApparentWind,
    Attitude,
    GpsFix,
    SimLinkError,
    decode_actuators,
    encode_actuators,
    encode_apparent_wind,
    encode_attitude,
    encode_gps,
    received_actuators,
    received_attitude,
    received_gps,
    received_wind,
)

LINK = new_link(system_id=SIM_SYSTEM_ID, component_id=SIM_COMPONENT_ID)
READER = new_link(system_id=0, component_id=0)
TIME = st.integers(0, 2**40)
ANGLE = st.floats(-4.0, 4.0, allow_nan=False)
RATE = st.floats(-50.0, 50.0, allow_nan=False)


def _carried(messages) -> list:
    return READER.parse_buffer(b"".join(pack(LINK, m) for m in messages)) or []


def _same(a, b) -> bool:
    """Equal field by field, bit for bit (NaN equals NaN)."""
    for name in a.__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y or type(x) is not type(y):
            return False
    return True


@settings(max_examples=300, deadline=None)
@given(
    time_usec=TIME,
    lat=st.floats(-89.9, 89.9),
    lon=st.floats(-180.0, 180.0),
    alt=st.floats(-1000.0, 9000.0),
    velocity=st.tuples(*(st.floats(-400.0, 400.0),) * 3),
    fix_type=st.integers(0, 6),
    satellites=st.integers(0, 40),
    dop=st.tuples(st.floats(0.0, 600.0), st.floats(0.0, 600.0)),
)
def test_a_gps_fix_is_received_as_the_wire_carries_it(time_usec, lat, lon, alt, velocity, fix_type, satellites, dop):
    fix = GpsFix(
        time_usec, lat, lon, alt, *velocity, fix_type=fix_type, satellites=satellites, hdop=dop[0], vdop=dop[1]
    )
    frames = FrameAssembler()
    frames.add(_carried([encode_gps(LINK, fix)])[0])
    attitude = Attitude(time_usec, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    frame = frames.add(_carried([encode_attitude(LINK, attitude)])[0])
    assert frame is not None and frame.gps is not None and _same(frame.gps, received_gps(fix))


@settings(max_examples=300, deadline=None)
@given(
    time_usec=TIME,
    angles=st.tuples(ANGLE, ANGLE, ANGLE),
    rates=st.tuples(RATE, RATE, RATE),
    wind=st.tuples(ANGLE, RATE),
)
def test_an_attitude_and_a_wind_reading_are_received_as_the_wire_carries_them(time_usec, angles, rates, wind):
    attitude = Attitude(time_usec, *angles, *rates)
    reading = ApparentWind(time_usec, *wind)
    frames = FrameAssembler()
    frame = None
    for message in _carried([*encode_apparent_wind(LINK, reading), encode_attitude(LINK, attitude)]):
        frame = frames.add(message) or frame
    assert frame is not None and frame.wind is not None
    assert _same(frame.attitude, received_attitude(attitude)) and _same(frame.wind, received_wind(reading))


@settings(max_examples=300, deadline=None)
@given(
    time_usec=TIME,
    rudder=st.floats(allow_nan=True, allow_infinity=True, width=64) | st.floats(-1.5, 1.5),
    sail=st.floats(allow_nan=True, allow_infinity=True, width=64) | st.floats(-0.5, 1.5),
    lockstep=st.booleans(),
    armed=st.booleans(),
)
def test_an_actuator_command_is_received_as_the_wire_carries_it(time_usec, rudder, sail, lockstep, armed):
    if any(math.isfinite(v) and abs(v) > 3.4e38 for v in (rudder, sail)):
        return  # beyond float32: the wire cannot carry it at all (pymavlink raises), nothing to compare
    command = ActuatorCommand(time_usec, rudder, sail, lockstep=lockstep, armed=armed)
    (message,) = _carried([encode_actuators(LINK, command)])
    try:
        wire = decode_actuators(message)
    except SimLinkError as err:
        with pytest.raises(SimLinkError, match="non-finite"):
            received_actuators(command)
        assert "non-finite" in str(err)
        return
    direct = received_actuators(command)
    assert _same(direct[0], wire[0]) and direct[1] == wire[1]


@settings(max_examples=300, deadline=None)
@given(
    voltage=st.floats(allow_nan=True, allow_infinity=True) | st.floats(0.0, 70.0),
    current=st.floats(allow_nan=True, allow_infinity=True) | st.floats(-5.0, 400.0),
    consumed=st.floats(allow_nan=True, allow_infinity=True) | st.floats(0.0, 1e7),
    remaining=st.floats(allow_nan=True, allow_infinity=True) | st.floats(-0.5, 1.5),
)
def test_a_battery_report_is_received_as_the_wire_carries_it(voltage, current, consumed, remaining):
    """Any value packs (out of range: clamped; not finite: MAVLink's unknown, received as NaN)."""
    from sailcommon.simlink import BatteryReading, encode_battery, received_battery

    reading = BatteryReading(voltage_v=voltage, current_a=current, consumed_ah=consumed, remaining=remaining)
    frames = FrameAssembler()
    frame = None
    for message in _carried([encode_battery(LINK, reading), encode_attitude(LINK, Attitude(0, *(0.0,) * 6))]):
        frame = frames.add(message) or frame
    assert frame is not None and frame.battery is not None
    assert _same(frame.battery, received_battery(reading))
    if math.isfinite(voltage) and 0 <= voltage < 65.0:
        assert frame.battery.voltage_v == pytest.approx(voltage, abs=5e-4)
