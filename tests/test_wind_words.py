"""No wind read the wrong way round: the two forms convert both ways, both inputs name the same wind, and every
direction a person reads says which form it is (the marine 'from', compass; the toward form labelled too)."""

import math
import re
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from groundstation.status import Status, format_status
from runner.report import _wind_text
from runner.scenario import ScenarioError, parse_scenario, wind_words
from sailcommon.wind_text import from_compass_deg, toward_ccw_east_deg, wind_both_text, wind_from_text
from sitl.run_cli import parse_wind, parse_wind_from

FROM_LABEL = re.compile(r"from (\d{3}) \(compass\)")
TOWARD_LABEL = re.compile(r"toward (-?[\d.]+) deg \(CCW from East\)")


@given(st.floats(-180.0, 180.0, exclude_min=True))
def test_toward_and_from_convert_both_ways(toward):
    back = toward_ccw_east_deg(from_compass_deg(toward))
    assert -180.0 < back <= 180.0
    assert abs((back - toward + 180.0) % 360.0 - 180.0) < 1e-9  # the same direction (-180 is 180)


def test_the_paper_s_wind_is_from_the_north_east():
    assert from_compass_deg(-135.0) == pytest.approx(45.0)  # toward the south-west
    assert from_compass_deg(90.0) == pytest.approx(180.0)  # toward the North: a southerly
    assert toward_ccw_east_deg(270.0) == pytest.approx(0.0)  # a westerly blows toward the East


def test_sitl_takes_either_form_for_the_same_wind():
    assert parse_wind_from("5@045") == pytest.approx(parse_wind("5@-135"))
    with pytest.raises(Exception, match="compass degrees 0-360"):
        parse_wind_from("5@400")


def _scenario(environment: str):
    return parse_scenario(
        f'name = "w"\n[environment]\n{environment}\n[[waypoints]]\nx_m = 50.0\ny_m = 0.0\n', source="w.toml"
    )


def test_a_scenario_takes_wind_or_wind_from_never_both():
    assert _scenario('wind_from = "5@045"').environment.wind == _scenario('wind = "5@-135"').environment.wind
    for both_or_none in ('wind = "5@-135"\nwind_from = "5@045"', "seed = 3"):
        with pytest.raises(ScenarioError, match="needs one wind"):
            _scenario(both_or_none)


def _labelled_from(text: str) -> float:
    (found,) = FROM_LABEL.findall(text)
    return float(found)


def test_every_printed_direction_carries_its_label_and_means_it():
    environment = _scenario('wind = "5@-135"').environment
    words = wind_words(environment)  # `scenario check`, the recordings' properties
    assert _labelled_from(words) == 45.0 and float(TOWARD_LABEL.findall(words)[0]) == -135.0
    assert _labelled_from(wind_both_text(5.0, -135.0)) == 45.0  # sitl's start-up line
    figure = _wind_text(_scenario('wind_from = "5@045"'))  # the figure's box, beside the arrow
    assert _labelled_from(figure) == 45.0 and "arrow: where it blows" in figure
    rows = dict(format_status(Status(true_wind_from_deg=45.0, true_wind_speed_m_s=5.0, true_wind_angle_deg=30.0)))
    assert _labelled_from(rows["true wind"]) == 45.0  # `groundstation status` and `watch`
    assert (
        "(+ starboard)"
        in dict(format_status(Status(apparent_wind_angle_deg=20.0, apparent_wind_speed_m_s=4.0)))["apparent wind"]
    )
    assert wind_from_text(5.0, 359.7) == "5.0 m/s from 000 (compass)"


@pytest.mark.e2e
def test_sitl_s_start_up_line_gives_both_forms_labelled():
    lines = []
    for wind in (["--wind", "5@-135"], ["--wind-from", "5@045"]):
        result = subprocess.run(
            [sys.executable, "-m", "sitl", "--port", "0", *wind, "--duration", "0.2"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 0, result.stderr
        (line,) = [line for line in result.stdout.splitlines() if line.startswith("sitl: wind")]
        lines.append(line)
        assert _labelled_from(line) == 45.0 and float(TOWARD_LABEL.findall(line)[0]) == -135.0
    assert lines[0] == lines[1]
    assert math.isclose(*(float(TOWARD_LABEL.findall(line)[0]) for line in lines))
