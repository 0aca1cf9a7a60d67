"""Every file parser fed garbage: only its own error escapes, and the message names the file and the line
or key. Parameter TOML (boat, vehicle, control), polars, the autopilot's state file, ground-station
parameter files. (Plan files and scenario files have theirs in test_groundstation_formats.py and
test_scenarios.py.)

Each parser gets (a) arbitrary bytes read through its real loader, (b) plausible but hostile content
(the right layout with wrong types, NaN, infinities, huge and negative numbers, unknown keys), and
(c) examples that show the message."""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.control.params import ControlParams, load_control_params
from autopilot.mission import ItemError, MissionItem, StateFileError, StoredPlans, fence_from_items
from autopilot.params import ParameterTable, VehicleParams, load_vehicle_params
from groundstation.formats import PlanFileError, read_text_file
from groundstation.param_file import ParamFileError, parse_params
from sailcommon.boat import BoatParams, load_boat_params, reference_boat_params
from sailcommon.gcslink import item_to_message
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack
from sailcommon.params import ParamsError, from_mapping, load_toml, loads_toml, specs
from sailcommon.polar import PolarError, load_polar, parse_pol

# An escaped RecursionError or OverflowError is not a ValueError: the tests catch only the parser's error,
# so anything else fails the test with its traceback.
GARBAGE = st.binary(max_size=400)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """A folder shared by the examples of a test (function-scoped tmp_path does not mix with @given)."""
    return tmp_path_factory.mktemp("parsers")


def _written(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def _quoted(names: object) -> set[str]:
    return {repr(str(name)) for name in names}  # as the messages quote a key: 'mass_kg'


# -- TOML parameter files: the boat, the vehicle, the control tuning ---------------------------------------


class _Literal(str):
    """A TOML value written as is."""


_TOML_LITERALS = st.sampled_from(
    [
        "nan",
        "-nan",
        "+inf",
        "-inf",
        "1e999",
        "-1e999",
        "1e-400",
        "0x7fffffffffffffff",
        "0o777",
        "0b101",
        "1_000.5",
        "-0.0",
        "+1",
        "1979-05-27T07:32:00Z",
        "1979-05-27",
        "07:32:00",
        "''",
        "[]",
        "{}",
        "[[]]",
        "'''x'''",
    ]
).map(_Literal)
_HOSTILE_SCALARS = st.one_of(
    st.floats(),  # NaN, the infinities, subnormals, +-1.8e308
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),  # beyond any float: tomllib reads integers unbounded
    st.sampled_from([0, -1, 2**63, 2**64, 10**309, -(10**309)]),
    st.booleans(),
    st.text(max_size=8),
    st.datetimes(),
    st.dates(),
    _TOML_LITERALS,
)
_TOML_VALUES = st.recursive(
    _HOSTILE_SCALARS,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=6,
)
_KEYS = st.one_of(st.text(max_size=10), st.from_regex(r"[a-z_]{1,12}", fullmatch=True))


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key, ensure_ascii=False)


def _toml_value(value: object) -> str:
    if isinstance(value, _Literal):
        return str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON's escapes are TOML's (a raw DEL is invalid TOML)
    if isinstance(value, (datetime.date, datetime.datetime)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    assert isinstance(value, dict)
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _toml(top: dict, tables: dict[str, dict]) -> str:
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in top.items()]
    for name, table in tables.items():
        lines.append(f"[{_toml_key(name)}]")
        lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _defaults(instance: object) -> dict[str, float]:
    return {name: getattr(instance, name) for name in specs(type(instance))}


@st.composite
def _parameter_files(draw, defaults: dict[str, float], table: str, *, partial: bool) -> tuple[str, set[str]]:
    """A parameter file of the right layout with a few hostile edits; -> (TOML text, every key in it)."""
    names = list(defaults)
    kept = names if not partial else draw(st.lists(st.sampled_from(names), unique=True))
    values: dict[str, object] = {name: defaults[name] for name in kept}
    for name in draw(st.lists(st.sampled_from(names), max_size=3, unique=True)):
        if draw(st.booleans()):
            values.pop(name, None)
        else:
            values[name] = draw(_TOML_VALUES)
    values.update(draw(st.dictionaries(_KEYS, _TOML_VALUES, max_size=2)))  # unknown keys
    # Mostly the right table alone, so that the checks of its keys run (Hypothesis favours 0: rare is 7).
    top = draw(st.dictionaries(_KEYS, _TOML_VALUES, min_size=1, max_size=1)) if draw(st.integers(0, 7)) == 7 else {}
    name = draw(st.sampled_from([table.upper(), "extra"])) if draw(st.integers(0, 7)) == 7 else table
    return _toml(top, {name: values}), set(names) | set(values) | set(top) | {name}


def _assert_names_the_file_and_key(message: str, source: str, keys: set[str]) -> None:
    assert message.startswith(f"{source}: "), message
    place = re.search(r"\(at line \d+, column \d+\)|missing table \[\w+\]|nested too deeply", message)
    assert place or any(key in message for key in _quoted(keys)), message


TOML_LOADERS = {
    "boat": (BoatParams, reference_boat_params(), False),
    "vehicle": (VehicleParams, VehicleParams(), True),
    "control": (ControlParams, ControlParams(), True),
}


@settings(max_examples=150, deadline=None)
@given(
    st.one_of(
        GARBAGE,
        st.text(alphabet="[]{}=\"'.,#\n\t\r abefilnrstu0123456789+-_:eE\\", max_size=200).map(str.encode),
    ),
    st.sampled_from(["", "[boat]\n", "[vehicle]\n", "[control]\n"]),
)
def test_garbage_parameter_files_give_a_params_error_naming_the_file(scratch, data, prefix):
    path = _written(scratch, "params.toml", prefix.encode() + data)
    for load in (load_boat_params, load_vehicle_params, load_control_params):
        try:
            load(path)
        except ParamsError as err:
            assert str(err).startswith(f"{path}: "), err


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_hostile_parameter_files_are_refused_by_file_and_key(scratch, data):
    table = data.draw(st.sampled_from(sorted(TOML_LOADERS)))
    cls, defaults, partial = TOML_LOADERS[table]
    text, keys = data.draw(_parameter_files(_defaults(defaults), table, partial=partial))
    path = _written(scratch, f"{table}.toml", text.encode())
    try:
        loaded = load_toml(cls, path, table=table, partial=partial)
    except ParamsError as err:
        _assert_names_the_file_and_key(str(err), str(path), keys)
    else:  # whatever is taken is within the declared rules
        for name, spec in specs(cls).items():
            assert spec.admits(getattr(loaded, name)), name
    try:  # the same text without a file: the message names the given source
        loads_toml(cls, text, source="<given>", table=table, partial=partial)
    except ParamsError as err:
        _assert_names_the_file_and_key(str(err), "<given>", keys)


_NUMBERS = st.one_of(
    st.floats(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([0, -1, 0.5, 1e308, 10**309, -(10**309), math.nan, -math.inf]),
)


@settings(max_examples=150, deadline=None)
@given(
    st.dictionaries(
        st.one_of(st.sampled_from(sorted(specs(VehicleParams))), _KEYS), st.one_of(_NUMBERS, _TOML_VALUES), max_size=6
    )
)
def test_a_hostile_mapping_is_refused_by_key(table):
    try:
        loaded = from_mapping(VehicleParams, table, source="m.toml", partial=True)
    except ParamsError as err:
        _assert_names_the_file_and_key(str(err), "m.toml", set(table) | set(specs(VehicleParams)))
    else:
        assert all(spec.admits(getattr(loaded, name)) for name, spec in specs(VehicleParams).items())


REFERENCE_BOAT = _toml({}, {"boat": _defaults(reference_boat_params())})


@pytest.mark.parametrize(
    "text, message",
    [
        (b"\xff\xfe[boat]", r"boat\.toml: not a text file \(UTF-8\): invalid start byte at byte 0"),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", f"mass_kg = {10**400}").encode(),
            r"boat\.toml: 'mass_kg' = an integer of 401 digits \[kg\] is beyond any float: must be > 0",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = " + "[" * 100_000 + "]" * 100_000).encode(),
            r"boat\.toml: not valid TOML: nested too deeply",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = " + "{a = " * 100_000 + "1" + "}" * 100_000).encode(),
            r"boat\.toml: not valid TOML: nested too deeply",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = 1" + "0" * 5000).encode(),
            r"boat\.toml: not valid TOML: Exceeds the limit \(4300 digits\)",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = +inf").encode(),
            r"boat\.toml: 'mass_kg' = inf \[kg\] breaks the rule: must be > 0",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = {value = 350.0}").encode(),
            r"boat\.toml: 'mass_kg' must be a number in kg, got dict \{'value': 350\.0\}",
        ),
        (
            REFERENCE_BOAT.replace("mass_kg = 350.0", "mass_kg = 1979-05-27").encode(),
            r"boat\.toml: 'mass_kg' must be a number in kg, got date",
        ),
        (b"[[boat]]\nmass_kg = 1\n", r"boat\.toml: missing table \[boat\]"),
        (REFERENCE_BOAT.replace("[boat]", "[boat]\n[boat]").encode(), r"boat\.toml: not valid TOML: .*\(at line 2"),
    ],
    ids=["not_utf8", "huge_int", "deep_array", "deep_table", "5000_digits", "inf", "table", "date", "array", "twice"],
)
def test_bad_boat_files_say_what_and_where(tmp_path, text, message):
    with pytest.raises(ParamsError, match=message):
        load_boat_params(_written(tmp_path, "boat.toml", text))


@pytest.mark.parametrize(
    "text, message",
    [
        ("[vehicle]\nfence_action = 1.5\n", r"'fence_action' = 1\.5 \[enum\] breaks the rule: must be a whole number"),
        ("[vehicle]\nnav_corridor_m = -1e999\n", r"'nav_corridor_m' = -inf \[m\] breaks the rule: must be > 0"),
        (f"[vehicle]\nnav_planner = -{10**309}\n", r"'nav_planner' = an integer of 310 digits \[enum\] is beyond any"),
        ("[vehicle]\nnav_planner = true\n", r"'nav_planner' must be a number in enum, got bool True"),
        ("[vehicle]\nNAV_PLANNER = 1\n", r"unknown key\(s\) 'NAV_PLANNER'; known keys are: nav_no_go_rad"),
        ("nav_planner = 1\n", r"missing table \[vehicle\]"),
        ("x = 1\n[vehicle]\n", r"unknown top-level key\(s\) 'x'"),
    ],
)
def test_bad_vehicle_files_say_what_and_where(tmp_path, text, message):
    with pytest.raises(ParamsError, match=rf"vehicle\.toml: {message}"):
        load_vehicle_params(_written(tmp_path, "vehicle.toml", text.encode()))


def test_a_folder_or_nothing_in_place_of_a_parameter_file(tmp_path):
    for load in (load_boat_params, load_vehicle_params, load_control_params):
        with pytest.raises(ParamsError, match=rf"{re.escape(str(tmp_path))}: cannot read parameter file: Is a dir"):
            load(tmp_path)


# -- polar files -----------------------------------------------------------------------------------------

_POLAR_CELLS = st.one_of(
    st.floats().map(repr),
    st.integers(-10, 400).map(str),
    st.sampled_from(["", "1e999", "-1e999", "NaN", "-inf", "1_0", "0x10", "fast", "٣", "１", "+5", ".5", "5.", "-0"]),
)


@st.composite
def _polar_files(draw) -> tuple[str, int]:
    """A polar table with the right layout and a few hostile edits; -> (text, its number of lines)."""
    tws = sorted(draw(st.sets(st.floats(0.5, 60), min_size=1, max_size=4)))
    twa = sorted(draw(st.sets(st.integers(0, 180), min_size=2, max_size=5)))
    header = draw(_POLAR_CELLS) if draw(st.integers(0, 7)) == 7 else draw(st.sampled_from(["TWA\\TWS", "twa/tws"]))
    rows = [[header, *map(repr, tws)]]
    rows += [[str(angle), *(repr(draw(st.floats(0, 20))) for _ in tws)] for angle in twa]
    for _ in range(draw(st.integers(0, 3))):
        row = draw(st.sampled_from(rows[::-1]))  # the header last: Hypothesis favours the first choice
        column = draw(st.integers(0, len(row)))
        edit = draw(st.sampled_from(["replace", "insert", "delete"]))
        if edit == "replace" and column < len(row):
            row[column] = draw(_POLAR_CELLS)
        elif edit == "insert":
            row.insert(column, draw(_POLAR_CELLS))
        elif column < len(row):
            del row[column]
    separator = draw(st.sampled_from(["\t", ";", " ", "  ", "\t ;"]))
    lines = [separator.join(row) for row in rows]
    for _ in range(draw(st.integers(0, 2))):  # comments and blank lines move the line numbers
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(["", "# comment", "   "])))
    if draw(st.booleans()):  # two lines swapped: rows out of order, or the header not first
        first, second = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
        lines[first], lines[second] = lines[second], lines[first]
    return draw(st.sampled_from(["\n", "\r\n"])).join(lines), len(lines)


# Whole-table rules: no single line is at fault (or, for subnormal speeds and angles, only after the
# conversion to SI collapses two of them).
_TABLE_LEVEL = r"empty polar file|a polar needs at least 2|true wind (speeds|angles) must ascend|boat speeds must"


@settings(max_examples=150, deadline=None)
@given(st.one_of(GARBAGE, st.text(alphabet="TWAS\\/\t;# \n.0123456789eE+-naif", max_size=200).map(str.encode)))
def test_garbage_polar_files_give_a_polar_error_naming_the_file(scratch, data):
    path = _written(scratch, "boat.pol", data)
    try:
        load_polar(path)
    except PolarError as err:
        assert str(err).startswith(f"{path}:"), err


@settings(max_examples=200, deadline=None)
@given(_polar_files())
def test_hostile_polar_tables_are_refused_by_file_and_line(scratch, polar_file):
    text, line_count = polar_file
    path = _written(scratch, "boat.pol", text.encode())
    try:
        polar = load_polar(path)
    except PolarError as err:
        message = str(err)
        line = re.match(rf"{re.escape(str(path))}:(\d+): ", message)
        assert line or re.match(rf"{re.escape(str(path))}: ({_TABLE_LEVEL})", message), message
        if line:
            assert 1 <= int(line.group(1)) <= line_count, message
    else:
        assert np.all(np.diff(polar.twa_rad) > 0) and np.all(np.diff(polar.tws_m_s) > 0)
        assert np.all(np.isfinite(polar.speed_m_s)) and np.all(polar.speed_m_s >= 0)


@pytest.mark.parametrize(
    "text, message",
    [
        (b"\xff\xfe\x00", r": not a text file \(UTF-8\): invalid start byte at byte 0"),
        (b"TWA\\TWS\t6\n90\t1\n45\t1\n", r":3: true wind angles must ascend within 0-180 degrees, got 45 after 90"),
        (b"TWA\\TWS\t6\n0\t1\n270\t1\n", r":3: true wind angles must ascend within 0-180 degrees, got 270 after 0"),
        (b"TWA\\TWS\t6\n-5\t1\n90\t1\n", r":2: true wind angles must ascend within 0-180 degrees, got -5$"),
        (b"# mine\nTWA\\TWS\t12\t6\n0\t1\t1\n", r":2: true wind speeds must ascend and be > 0, got \['12', '6'\]"),
        (b"TWA\\TWS\t0\t6\n0\t1\t1\n", r":1: true wind speeds must ascend and be > 0"),
        (b"TWA\\TWS\t6\n0\t1\n\n90\t-0.5\n", r":4: boat speeds must be finite and >= 0, got \['-0.5'\]"),
        (b"TWA\\TWS\t6\n0\t1e999\n", r":2: boat speed '1e999' is not finite"),
        (b"TWA\\TWS\t6\n90\t1\n", r": a polar needs at least 2 true wind angles"),
    ],
)
def test_bad_polar_files_say_what_and_where(tmp_path, text, message):
    with pytest.raises(PolarError, match=rf"^{re.escape(str(tmp_path / 'boat.pol'))}{message}"):
        load_polar(_written(tmp_path, "boat.pol", text))


def test_a_folder_in_place_of_a_polar_file(tmp_path):
    with pytest.raises(PolarError, match=rf"{re.escape(str(tmp_path))}: cannot read polar file: Is a directory"):
        load_polar(tmp_path)
    with pytest.raises(PolarError, match=r"^given: empty polar file"):
        parse_pol("# nothing\n\n", source="given")


# -- the autopilot's state file -------------------------------------------------------------------------------

LAT, LON = 472667000, 86667000
PLANS = StoredPlans(
    mission=(
        MissionItem(seq=0, frame=M.MAV_FRAME_GLOBAL, command=M.MAV_CMD_NAV_WAYPOINT, x=LAT, y=LON),
        MissionItem(seq=1, frame=6, command=M.MAV_CMD_NAV_WAYPOINT, param3=math.nan, x=LAT + 3000, y=LON + 2000),
        MissionItem(seq=2, frame=6, command=M.MAV_CMD_NAV_WAYPOINT, param2=7.0, param4=math.inf, x=LAT, y=LON + 5000),
        MissionItem(seq=3, frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_NAV_RETURN_TO_LAUNCH),
    ),
    fence_items=(
        MissionItem(seq=0, frame=6, command=M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=800.0, x=LAT, y=LON),
        *(
            MissionItem(seq=seq, frame=6, command=M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, param1=3.0, x=x, y=y)
            for seq, (x, y) in enumerate([(LAT + 900, LON), (LAT + 900, LON + 900), (LAT + 1800, LON)], start=1)
        ),
        MissionItem(seq=4, frame=6, command=M.MAV_CMD_NAV_FENCE_RETURN_POINT, x=LAT, y=LON),
    ),
    parameters=ParameterTable().with_value("NAV_ACCEPT_M", 7.0).as_dict(),
)
_JSON_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(),  # written as the NaN and Infinity literals Python's json reads
    st.text(max_size=8),
    st.sampled_from(["nan", "inf", "-inf", "1e999", "", "x", 16, 5003, 2**31, -1]),
)
_JSON_VALUES = st.recursive(
    _JSON_SCALARS,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6,
)
_STATE_KEYS = ["version", "mission", "fence", "parameters", *(f.name for f in dataclasses.fields(MissionItem))]
_STATE_PLACE = r"state file {path}: (cannot be read: |not usable \(.*(line \d+|nested too deeply|version 1|mission|fence|parameters))"


def _places(value: object, where: tuple = ()):
    """Every place in a JSON document, as the keys and indexes that lead there."""
    yield where
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from _places(inner, (*where, key))
    elif isinstance(value, list):
        for index, inner in enumerate(value):
            yield from _places(inner, (*where, index))


def _edited(document: object, data: st.DataObject) -> object:
    """The document with one to three hostile edits: a value replaced, a key or element removed or added."""
    for _ in range(data.draw(st.integers(1, 3))):
        # The deepest places first: Hypothesis favours the first choice, and the root says only "not a state file".
        where = data.draw(st.sampled_from(list(_places(document))[::-1]))
        edit = data.draw(st.sampled_from(["replace", "remove", "add"]))
        if not where:
            if edit == "replace":
                document = data.draw(_JSON_VALUES)
            continue
        parent: object = document
        for step in where[:-1]:
            parent = parent[step]  # type: ignore[index]
        assert isinstance(parent, (dict, list))
        target = parent[where[-1]]  # type: ignore[index,call-overload]
        if edit == "replace":
            parent[where[-1]] = data.draw(_JSON_VALUES)  # type: ignore[index,call-overload]
        elif edit == "remove":
            del parent[where[-1]]  # type: ignore[call-overload]
        elif isinstance(target, dict):
            target[data.draw(st.one_of(st.sampled_from(_STATE_KEYS), st.text(max_size=5)))] = data.draw(_JSON_VALUES)
        elif isinstance(target, list):
            target.append(data.draw(_JSON_VALUES))
    return document


def _used_as_the_vehicle_does(plans: StoredPlans, source: str) -> None:
    """What the autopilot does with loaded plans at start-up and when a ground station downloads them."""
    if plans.parameters:
        try:
            ParameterTable.from_dict(plans.parameters, source=source)
        except ParamsError as err:
            message = str(err)
            assert message.startswith(f"{source}: ") and any(
                n in message or repr(n) in message for n in plans.parameters
            )
    with contextlib.suppress(ItemError):  # the vehicle warns and flies without the fence
        fence_from_items(plans.fence_items)
    link = new_link(system_id=1, component_id=1)
    for mission_type, items in (
        (M.MAV_MISSION_TYPE_MISSION, plans.mission),
        (M.MAV_MISSION_TYPE_FENCE, plans.fence_items),
    ):
        for item in items:
            pack(link, item_to_message(link, item, target_system=255, target_component=190, mission_type=mission_type))


@pytest.fixture(scope="module")
def saved_state(scratch) -> dict:
    PLANS.save(scratch / "saved.json")
    return json.loads((scratch / "saved.json").read_text())


def _loaded_or_refused_by_place(path):
    """A state file either loads into plans the vehicle can fly, or is refused naming the file and the key."""
    try:
        plans = StoredPlans.load(path)
    except StateFileError as err:
        assert re.match(_STATE_PLACE.format(path=re.escape(str(path))), str(err)), err
    else:
        _used_as_the_vehicle_does(plans, str(path))


@settings(max_examples=150, deadline=None)
@given(
    st.one_of(
        GARBAGE,
        st.text(alphabet='{}[]",: \n0123456789.eE-+truefalsnNaIiy', max_size=200).map(str.encode),
        st.text(alphabet='{}[]",: 0123456789.-NaInfity', max_size=150).map(lambda t: ('{"version": 1, ' + t).encode()),
    )
)
def test_garbage_state_files_give_a_state_file_error_naming_the_file(scratch, data):
    path = _written(scratch, "state.json", data)
    _loaded_or_refused_by_place(path)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_hostile_state_files_are_refused_by_file_and_key(scratch, saved_state, data):
    document = _edited(json.loads(json.dumps(saved_state)), data)
    path = _written(scratch, "state.json", json.dumps(document, allow_nan=True).encode())
    _loaded_or_refused_by_place(path)


def test_a_saved_state_loads_as_it_was_saved(tmp_path):
    PLANS.save(tmp_path / "state.json")
    loaded = StoredPlans.load(tmp_path / "state.json")
    assert repr(loaded) == repr(PLANS)  # repr: NaN != NaN, but both read "nan"
    assert StoredPlans.load(tmp_path / "none.json") == StoredPlans()


def _state(**changes: object) -> str:
    data: dict = {"version": 1, "mission": [i.to_json() for i in PLANS.mission], "fence": [], "parameters": {}}
    data.update(changes)
    return json.dumps(data)


def _item(seq: int = 1, **changes: object) -> dict:
    return {**PLANS.mission[1].to_json(), "seq": seq, **changes}


@pytest.mark.parametrize(
    "text, message",
    [
        ("[" * 100_000 + "]" * 100_000, r"not usable \(nested too deeply\)"),
        (_state(mission=[[[[]]]] * 3), r"not usable \(mission\[0\]: must be an object, got list\)"),
        ("[1, 2]", r"not usable \(not a version 1 state file\)"),
        ('{"version": true}', r"not usable \(not a version 1 state file\)"),
        ('{"version": 1, "mission": {', r"not usable \(not JSON: Expecting property name .*: line 1 column 28"),
        (_state(mission=5), r"not usable \(mission: must be a list of items, got int\)"),
        (_state(parameters=[["CTL_R", 2]]), r"not usable \(parameters: must be an object of NAME: value, got list\)"),
        (_state(mission=[{"seq": 0}]), r"not usable \(mission\[0\]: missing key 'frame'\)"),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(frame=math.nan)]),
            r"not usable \(mission\[1\]\.frame: must be a whole number 0-255, got nan\)",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(x=10**400)]),
            r"not usable \(mission\[1\]\.x: must be a whole number -2147483648-2147483647, got 1000000",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(z=10**400)]),
            r"not usable \(mission\[1\]\.z: must be a number, got 1000000",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(param1=[1.0])]),
            r"not usable \(mission\[1\]\.param1: must be a number, got \[1\.0\]\)",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(param1=1e300)]),
            r"not usable \(mission\[1\]\.param1: 1e\+300 does not fit a float32\)",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(seq=7)]),
            r"not usable \(mission\[1\]\.seq: must be 1, got 7\)",
        ),
        (
            _state(mission=[PLANS.mission[0].to_json(), _item(param1="-1")]),
            r"not usable \(mission: item 1: hold time -1\.0 s must be >= 0\)",
        ),
        (
            # the vehicle would stop at start-up with a ValueError (int(nan)) grouping this fence
            _state(fence=[{**PLANS.fence_items[1].to_json(), "seq": 0, "param1": "nan"}]),
            r"not usable \(fence: item 0: a fence polygon needs at least 3 vertices, param1 says nan\)",
        ),
    ],
    ids=[
        "deep",
        "nested_lists",
        "list",
        "version_true",
        "not_json",
        "mission_number",
        "parameter_pairs",
        "missing_key",
        "nan_frame",
        "huge_x",
        "huge_z",
        "list_param",
        "beyond_float32",
        "seq",
        "negative_hold",
        "nan_polygon",
    ],
)
def test_bad_state_files_say_what_and_where(tmp_path, text, message):
    path = tmp_path / "state.json"
    path.write_text(text)
    with pytest.raises(StateFileError, match=rf"^state file {re.escape(str(path))}: {message}"):
        StoredPlans.load(path)


def test_unreadable_state_files_and_stored_parameters_name_the_file(tmp_path):
    path = _written(tmp_path, "state.json", b'{"version": 1, "mission": ["\xff"]}')
    with pytest.raises(StateFileError, match=rf"state file {re.escape(str(path))}: cannot be read: 'utf-8' codec"):
        StoredPlans.load(path)
    (tmp_path / "folder.json").mkdir()
    with pytest.raises(StateFileError, match=r"folder\.json: cannot be read: \[Errno 21\] Is a directory"):
        StoredPlans.load(tmp_path / "folder.json")
    for values, message in (
        ({"CTL_R": -1}, r"s\.json: CTL_R = -1\.0 \[1\] breaks the rule: must be >= 0\.001 and <= 100000"),
        ({"CTL_R": 10**400}, r"s\.json: CTL_R = an integer of 401 digits is beyond any float: must be >= 0\.001"),
        ({"NAV_PLANNER": math.inf}, r"s\.json: NAV_PLANNER = inf \[enum\] breaks the rule: must be a whole number"),
        ({"NAV_PLANNER": True}, r"s\.json: parameter NAV_PLANNER must be a number, got True"),
        ({"NAV_PLANNER": "2"}, r"s\.json: parameter NAV_PLANNER must be a number, got '2'"),
        ({"nav_planner": 2}, r"s\.json: unknown parameter 'nav_planner'"),
    ):
        with pytest.raises(ParamsError, match=f"^{message}"):
            ParameterTable.from_dict(values, source="s.json")


# -- ground-station parameter files ---------------------------------------------------------------------

_PARAM_NAMES = st.one_of(
    st.sampled_from(["CTL_R", "NAV_PLANNER", "A", "x_1"]),  # a small pool: names come twice
    st.from_regex(r"[A-Z_]{1,20}", fullmatch=True),
    st.text(max_size=6),
)
_PARAM_VALUES = st.one_of(
    st.floats().map(repr),
    st.integers().map(str),
    st.sampled_from(["nan", "-inf", "Infinity", "1e39", "-3.4028235e38", "1_0", "0x1", "٣", "9" * 400, "+.5", "5."]),
    st.text(max_size=5),
)


@st.composite
def _param_files(draw) -> tuple[str, int]:
    lines = []
    for _ in range(draw(st.integers(0, 6))):
        cells = [draw(_PARAM_NAMES), draw(_PARAM_VALUES)]
        if draw(st.integers(0, 5)) == 0:
            cells.append(draw(_PARAM_VALUES))
        line = draw(st.sampled_from([" ", ",", "\t", ", ", "  "])).join(cells)
        lines.append(line + draw(st.sampled_from(["", "", "  # note", "#"])))
        if draw(st.integers(0, 4)) == 0:
            lines.append(draw(st.sampled_from(["", "# saved", "   "])))
    text = draw(st.sampled_from(["\n", "\r\n"])).join(lines)
    return text, len(text.splitlines())


@settings(max_examples=150, deadline=None)
@given(st.one_of(GARBAGE, st.text(alphabet="AZ_09 ,\t#\n.eE+-naif", max_size=200).map(str.encode)))
def test_garbage_parameter_files_of_the_ground_station_name_the_file(scratch, data):
    path = _written(scratch, "saved.parm", data)
    try:  # as `groundstation param load` reads them
        parse_params(read_text_file(path, what="a parameter file"), source=str(path))
    except PlanFileError as err:
        assert str(err).startswith(f"{path}: "), err
    except ParamFileError as err:
        assert re.match(rf"{re.escape(str(path))}:\d+: ", str(err)), err


@settings(max_examples=200, deadline=None)
@given(_param_files())
def test_hostile_parameter_lines_are_refused_by_file_and_line(param_file):
    text, line_count = param_file
    try:
        values = parse_params(text, source="saved.parm")
    except ParamFileError as err:
        line = re.match(r"saved\.parm:(\d+): ", str(err))
        assert line and 1 <= int(line.group(1)) <= line_count, err
    else:
        for name, value in values.items():
            assert re.fullmatch(r"[A-Za-z0-9_]{1,16}", name) and abs(value) <= 3.4028234663852886e38, (name, value)


def test_bad_parameter_files_of_the_ground_station_say_where(tmp_path):
    with pytest.raises(PlanFileError, match=r"saved\.parm: not a text file \(invalid start byte at byte 4\)"):
        read_text_file(_written(tmp_path, "saved.parm", b"A 1\n\xff"), what="a parameter file")
    with pytest.raises(PlanFileError, match=rf"{re.escape(str(tmp_path))}: not a regular file"):
        read_text_file(tmp_path, what="a parameter file")
    for text, message in (
        ("A 1\r\n\r\nB 9" + "9" * 400 + "\n", r"p\.parm:3: B: 9{401} does not fit a MAVLink parameter \(float32\)"),
        ("A,1,2\n", r"p\.parm:1: expected 'NAME VALUE', got 'A,1,2'"),
        ("A-B 1\n", r"p\.parm:1: 'A-B' is not a parameter name"),
        ("A Infinity # a comment\n", r"p\.parm:1: A: Infinity is not a finite number"),
    ):
        with pytest.raises(ParamFileError, match=f"^{message}"):
            parse_params(text, source="p.parm")
