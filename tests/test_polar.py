"""Polars: the .pol format, interpolation, the shipped polar, the measurement and the CLI."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.params import ControlParams
from autopilot.polar import reference_polar
from runner.polar_tool import PolarSettings, measure_point, to_polar
from sailcommon.polar import (
    KNOTS_PER_M_S,
    PolarError,
    format_pol,
    load_polar,
    parse_pol,
)
from sitl.cli import main

SMALL_POL = "TWA\\TWS\t6\t12\n0\t0\t0\n45\t3\t5\n90\t4\t6\n180\t2\t4\n"


def test_parse_a_qtvlm_style_table():
    polar = parse_pol(SMALL_POL)
    np.testing.assert_allclose(polar.tws_m_s, np.array([6, 12]) / KNOTS_PER_M_S)
    np.testing.assert_allclose(np.degrees(polar.twa_rad), [0, 45, 90, 180])
    assert polar.speed_m_s[2, 1] == pytest.approx(6 / KNOTS_PER_M_S)


def test_semicolons_spaces_and_comments_are_accepted():
    text = "# my boat\ntwa/tws;6;12\n0;0;0\n90 4 6\n"
    assert parse_pol(text).speed_m_s.shape == (2, 2)


def test_format_round_trips():
    polar = parse_pol(SMALL_POL)
    again = parse_pol(format_pol(polar))
    np.testing.assert_allclose(again.speed_m_s, polar.speed_m_s, atol=1e-3 / KNOTS_PER_M_S)
    np.testing.assert_allclose(again.twa_rad, polar.twa_rad)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty polar file"),
        ("speed\t6\n0\t1\n", "the first cell must be 'TWA\\\\TWS'"),
        ("TWA\\TWS\t6\t12\n0\t1\n", ":2: expected a TWA and 2 boat speeds, got 2 cells"),
        ("TWA\\TWS\t6\n0\tfast\n", ":2: boat speed 'fast' is not a number"),
        ("TWA\\TWS\t6\n0\tnan\n", ":2: boat speed 'nan' is not finite"),
        ("TWA\\TWS\t6\n90\t1\n45\t1\n", "true wind angles must ascend"),
        ("TWA\\TWS\t12\t6\n0\t1\t1\n90\t1\t1\n", "true wind speeds must ascend"),
        ("TWA\\TWS\t6\n0\t-1\n90\t1\n", "boat speeds must be finite and >= 0"),
        ("TWA\\TWS\t6\n0\t1\n270\t1\n", "within 0-180 degrees"),
    ],
)
def test_bad_tables_say_where_and_why(text, message):
    with pytest.raises(PolarError, match=message):
        parse_pol(text, source="boat.pol")


def test_missing_file(tmp_path):
    with pytest.raises(PolarError, match="cannot read polar file"):
        load_polar(tmp_path / "none.pol")


def test_interpolation_is_exact_on_the_grid_and_linear_between():
    polar = parse_pol(SMALL_POL)
    tws = polar.tws_m_s
    assert polar.boat_speed_m_s(twa_rad=math.radians(90), tws_m_s=tws[1]) == pytest.approx(6 / KNOTS_PER_M_S)
    middle = polar.boat_speed_m_s(twa_rad=math.radians(67.5), tws_m_s=(tws[0] + tws[1]) / 2)
    assert middle == pytest.approx((3 + 5 + 4 + 6) / 4 / KNOTS_PER_M_S)
    # Symmetric in the side the wind comes from; calm gives zero; above the table it is held.
    assert polar.boat_speed_m_s(twa_rad=-math.radians(45), tws_m_s=tws[0]) == pytest.approx(3 / KNOTS_PER_M_S)
    assert polar.boat_speed_m_s(twa_rad=math.radians(45), tws_m_s=0.0) == 0.0
    assert polar.boat_speed_m_s(twa_rad=math.radians(45), tws_m_s=100.0) == pytest.approx(5 / KNOTS_PER_M_S)


def test_polar_tables_are_read_only():
    polar = parse_pol(SMALL_POL)
    with pytest.raises(ValueError):
        polar.speed_m_s[0, 0] = 1.0


def test_the_shipped_reference_polar():
    polar = reference_polar()
    np.testing.assert_allclose(polar.tws_m_s, np.arange(2.0, 11.0), rtol=1e-4)
    np.testing.assert_allclose(np.degrees(polar.twa_rad), np.arange(0.0, 181.0, 5.0))
    at_5 = polar.speed_m_s[:, 3]
    assert polar.boat_speed_m_s(twa_rad=0.0, tws_m_s=5.0) == 0.0  # in irons
    assert 0.78 < polar.boat_speed_m_s(twa_rad=math.pi / 2, tws_m_s=5.0) < 0.86
    vmg = at_5 * np.cos(polar.twa_rad)
    assert 40.0 <= math.degrees(polar.twa_rad[np.argmax(vmg)]) <= 45.0
    assert np.all(np.diff(polar.speed_m_s[18, :]) >= -1e-3)  # beam reach: faster in more wind


def test_measurement_reproduces_the_shipped_polar(model):
    point = measure_point(model, twa_deg=60.0, tws_m_s=5.0, control=ControlParams(), settings=PolarSettings())
    assert point.status == "ok"
    assert point.speed_m_s == pytest.approx(
        reference_polar().boat_speed_m_s(twa_rad=math.radians(60), tws_m_s=5.0), abs=2e-3
    )
    assert point.heel_deg > 0 and point.leeway_deg > 0  # to leeward, wind from port


def test_head_to_wind_is_stalled(model):
    point = measure_point(
        model, twa_deg=0.0, tws_m_s=5.0, control=ControlParams(), settings=PolarSettings(settle_s=60.0)
    )
    assert point.status == "stalled"
    assert (
        to_polar(
            [
                point,
                measure_point(
                    model, twa_deg=90.0, tws_m_s=5.0, control=ControlParams(), settings=PolarSettings(settle_s=60.0)
                ),
            ]
        ).speed_m_s[0, 0]
        == 0.0
    )


def test_cli_writes_table_csv_png_and_pol(tmp_path, capsys):
    csv_path, png_path, pol_path = tmp_path / "p.csv", tmp_path / "p.png", tmp_path / "p.pol"
    code = main(
        [
            "polar",
            "--tws",
            "5",
            "--tws",
            "8",
            "--step-deg",
            "45",
            "--settle-s",
            "60",
            "--average-s",
            "20",
            "--csv",
            str(csv_path),
            "--png",
            str(png_path),
            "--pol",
            str(pol_path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "TWS 5 m/s" in out and "TWS 8 m/s" in out and "best upwind VMG" in out
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) == 2 * 5
    assert {"twa_deg", "tws_m_s", "speed_m_s", "heel_deg", "leeway_deg", "status"} <= set(rows[0])
    assert {row["status"] for row in rows} <= {"ok", "stalled", "unsteady"}
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    polar = load_polar(pol_path)
    assert polar.speed_m_s.shape == (5, 2)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["polar"], "the following arguments are required: --tws"),
        (["polar", "--tws=-3"], "the value must be > 0"),
        (["polar", "--tws", "five"], "is not a number"),
        (["polar", "--tws", "5", "--frobnicate"], "unrecognized arguments: --frobnicate"),
        (["fly"], "unrecognized arguments: fly"),
    ],
)
def test_cli_rejects_bad_input_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as excinfo:
        main(argv)
    assert excinfo.value.code == 2
    assert message in capsys.readouterr().err


def test_cli_bad_boat_file_is_a_message_not_a_traceback(tmp_path, capsys):
    boat = tmp_path / "boat.toml"
    boat.write_text("[boat]\nmass_kg = -1\n")
    assert main(["polar", "--tws", "5", "--boat", str(boat)]) == 2
    err = capsys.readouterr().err
    assert "sitl polar:" in err and "Traceback" not in err


def test_cli_bad_step(capsys):
    assert main(["polar", "--tws", "5", "--step-deg", "7"]) == 2
    assert "twa_step_deg must divide 180" in capsys.readouterr().err


@pytest.mark.e2e
def test_sitl_console_script_is_installed():
    script = Path(sys.executable).parent / "sitl"
    assert script.exists(), f"{script}: the 'sitl' console script is not installed"
    result = subprocess.run(
        [str(script), "polar", "--tws", "5", "--step-deg", "90", "--settle-s", "30", "--average-s", "10"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "TWS 5 m/s" in result.stdout
