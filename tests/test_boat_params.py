"""Boat parameter files: the shipped reference boat loads; bad files say what and why."""

import dataclasses
import math
from importlib import resources

import pytest

from sailcommon.boat import (
    BoatParams,
    ParamsError,
    load_boat_params,
    reference_boat_params,
)
from sailcommon.params import specs

REFERENCE_TEXT = resources.files("sailcommon.data").joinpath("reference_boat.toml").read_text()


def write(tmp_path, text):
    path = tmp_path / "boat.toml"
    path.write_text(text)
    return path


def test_reference_boat_has_the_spec_values():
    p = reference_boat_params()
    assert (p.mass_kg, p.moi_z_kg_m2, p.sail_area_m2, p.rudder_stretching) == (350.0, 1066.0, 6.4, 2.326923076923077)
    assert math.isclose(p.rudder_rate_max_rad_s, math.pi / 30)
    assert math.isclose(p.sail_rate_max_rad_s, math.pi / 10)


def test_every_field_carries_unit_range_and_description():
    declared = specs(BoatParams)
    assert set(declared) == {f.name for f in dataclasses.fields(BoatParams)}
    for name, spec in declared.items():
        assert spec.unit and spec.doc, name


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        reference_boat_params().mass_kg = 1.0  # type: ignore[misc]


def test_a_users_own_file_loads(tmp_path):
    path = write(tmp_path, REFERENCE_TEXT.replace("mass_kg = 350.0", "mass_kg = 420"))
    assert load_boat_params(path).mass_kg == 420.0


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda t: t.replace("mass_kg = 350.0\n", ""), "missing key 'mass_kg'"),
        (lambda t: t.replace("mass_kg = 350.0", 'mass_kg = "heavy"'), "'mass_kg' must be a number in kg, got str"),
        (lambda t: t.replace("mass_kg = 350.0", "mass_kg = true"), "'mass_kg' must be a number in kg, got bool"),
        (
            lambda t: t.replace("mass_kg = 350.0", "mass_kg = -350.0"),
            "'mass_kg' = -350.0 [kg] breaks the rule: must be > 0",
        ),
        (lambda t: t.replace("mass_kg = 350.0", "mass_kg = nan"), "'mass_kg' = nan [kg] breaks the rule"),
        (lambda t: t + "keel_colour_rgb = 3\n", "unknown key(s) 'keel_colour_rgb'"),
        (lambda t: t.replace("[boat]", "[boot]"), "missing table [boat]"),
        (lambda t: t + "[extra]\nx = 1\n", "unknown top-level key(s) 'extra'"),
        (lambda t: t.replace("mass_kg = 350.0", "mass_kg = "), "not valid TOML"),
        (
            lambda t: t.replace("gybe_hysteresis_rad = 0.17453292519943295", "gybe_hysteresis_rad = 2.0"),
            "'gybe_hysteresis_rad' = 2.0 [rad] breaks the rule: must be >= 0 and < 1.5708",
        ),
    ],
    ids=[
        "missing",
        "wrong_type",
        "bool",
        "negative_mass",
        "nan",
        "unknown_key",
        "no_table",
        "unknown_table",
        "bad_toml",
        "out_of_range",
    ],
)
def test_bad_file_names_the_key_and_the_rule(tmp_path, edit, expected):
    path = write(tmp_path, edit(REFERENCE_TEXT))
    with pytest.raises(ParamsError) as excinfo:
        load_boat_params(path)
    assert expected in str(excinfo.value)
    assert str(path) in str(excinfo.value)


def test_missing_file_is_a_params_error(tmp_path):
    with pytest.raises(ParamsError, match="cannot read parameter file"):
        load_boat_params(tmp_path / "nowhere.toml")


def test_replace_validates():
    with pytest.raises(ParamsError, match=r"'moi_z_kg_m2' = 0\.0"):
        reference_boat_params().replace(moi_z_kg_m2=0.0)


def test_docs_parameters_page_is_current():
    from pathlib import Path

    from autopilot.paramdoc import render

    page = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"
    assert page.read_text() == render(), "regenerate: python -m autopilot.paramdoc > docs/parameters.md"
