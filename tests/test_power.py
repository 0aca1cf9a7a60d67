"""The simulated battery (sitl.power): the charge drawn is the integral of the load (an analytic result), the
actuators' motion costs energy, and the monitor's report follows the pack."""

import pytest

from sitl.power import PowerParams, battery_reading, drain_ah, load_w

PARAMS = PowerParams()


def test_a_steady_hotel_load_drains_as_power_over_voltage():
    """3 W for an hour at about 13.6 V: Q = P t / V, integrated (the voltage falls as the charge goes)."""
    used, dt = 0.0, 1.0
    for _ in range(3600):
        used = drain_ah(used, PARAMS.hotel_w, dt_s=dt, params=PARAMS)
    slope = (PARAMS.full_v - PARAMS.empty_v) / PARAMS.capacity_ah  # V per Ah used
    # dQ/dt = P / (V_full - slope Q): Q(t) solves V_full Q - slope Q^2 / 2 = P t
    p_t = PARAMS.hotel_w * 1.0  # W h
    exact = (PARAMS.full_v - (PARAMS.full_v**2 - 2 * slope * p_t) ** 0.5) / slope
    assert used == pytest.approx(exact, rel=1e-4)


def test_the_rudder_and_the_sheet_cost_power_when_they_move():
    still = load_w(rudder_step_rad=0.0, sheet_step_rad=0.0, dt_s=0.1, params=PARAMS)
    assert still == PARAMS.hotel_w
    rudder = load_w(rudder_step_rad=0.0105, sheet_step_rad=0.0, dt_s=0.1, params=PARAMS)  # its 6 deg/s limit
    assert rudder == pytest.approx(PARAMS.hotel_w + 10.5)
    both = load_w(rudder_step_rad=-0.0105, sheet_step_rad=0.0314, dt_s=0.1, params=PARAMS)
    assert both == pytest.approx(PARAMS.hotel_w + 10.5 + 31.4)


def test_the_report_follows_the_pack_and_a_flat_pack_stays_flat():
    full = battery_reading(0.0, 13.6, params=PARAMS)
    assert full.remaining == 1.0 and full.current_a == pytest.approx(1.0)
    assert full.voltage_v == pytest.approx(13.6 - 1.0 * PARAMS.internal_resistance_ohm)
    half = battery_reading(PARAMS.capacity_ah / 2, 12.8, params=PARAMS)
    assert half.remaining == pytest.approx(0.5) and half.voltage_v == pytest.approx(12.8 - 0.03)
    flat = drain_ah(PARAMS.capacity_ah - 1e-6, 1000.0, dt_s=3600.0, params=PARAMS)
    assert flat == PARAMS.capacity_ah and battery_reading(flat, 3.0, params=PARAMS).remaining == 0.0


def test_an_empty_voltage_above_full_is_refused():
    with pytest.raises(ValueError, match="must be below"):
        PowerParams(full_v=12.0, empty_v=13.0)
