"""Plan and parameter files: parsing, checks that name the line or key, lossless round trips."""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.formats import load_plan, parse_plan, save_plan
from groundstation.formats.local_toml import format_local_toml, parse_local_toml
from groundstation.formats.qgc_plan import format_qgc_plan, parse_qgc_plan
from groundstation.formats.wpl import format_wpl, parse_wpl
from groundstation.param_file import ParamFileError, format_params, parse_params
from groundstation.plan import Plan, PlanFileError, check_items
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M

HOME = (47.2667, 8.6667, 0.0)
PLAN_TOML = """
name = "channel"
[home]
lat_deg = 47.2667
lon_deg = 8.6667
[environment]
wind = "5@45"
[[waypoints]]
x_m = 100.0
y_m = 40.0
acceptance_radius_m = 5.0
[[waypoints]]
x_m = 20.0
y_m = -10.5
hold_s = 3.0
[[waypoints]]
kind = "loiter"
x_m = 0.0
y_m = 0.0
radius_m = 12.0
[[waypoints]]
kind = "rtl"
[[obstacles]]
x_m = 60.0
y_m = 30.0
radius_m = 10.0
[[obstacles]]
x_m = 60.0
y_m = 6.0
radius_m = 8.0
[[fence.polygons]]
inclusion = true
vertices_m = [[-20.0, -20.0], [120.0, -20.0], [120.0, 80.0], [-20.0, 80.0]]
[[fence.circles]]
inclusion = true
x_m = 0.0
y_m = 0.0
radius_m = 300.0
[fence.return_point]
x_m = 1.0
y_m = 2.0
[[rally]]
x_m = 0.0
y_m = -20.0
"""


def test_local_toml_is_metres_east_and_north_of_home():
    plan = parse_local_toml(PLAN_TOML, source="channel.toml")
    frame = LocalFrame(*HOME)
    first = plan.mission[1]
    x, y, _ = frame.to_local(first.lat_deg, first.lon_deg)
    assert (x, y) == (pytest.approx(100.0, abs=0.01), pytest.approx(40.0, abs=0.01))
    assert first.param2 == 5.0 and first.command == M.MAV_CMD_NAV_WAYPOINT
    assert [i.command for i in plan.mission] == [16, 16, 16, 17, 20]
    assert plan.mission[3].param3 == 12.0
    commands = [i.command for i in plan.fence]
    assert commands == [5001] * 4 + [5003, 5004, 5004, 5000]
    assert all(i.param1 == 4.0 for i in plan.fence[:4]) and plan.fence[5].param1 == 10.0
    assert len(plan.rally) == 1 and plan.rally[0].command == M.MAV_CMD_NAV_RALLY_POINT


@pytest.mark.parametrize("kind", ["toml", "qgc"])
def test_every_format_round_trips_a_whole_plan(kind):
    plan = parse_local_toml(PLAN_TOML, source="x.toml")
    if kind == "toml":
        text = format_local_toml(plan)
        again = parse_local_toml(text, source="y.toml")
        assert format_local_toml(again) == text
    else:
        plan = Plan(mission=plan.mission[:4], fence=plan.fence, rally=plan.rally)  # .plan: no RTL frame issue
        text = format_qgc_plan(plan)
        again = parse_qgc_plan(text, source="y.plan")
        assert format_qgc_plan(again) == text
    assert again.mission == plan.mission
    assert again.fence == plan.fence
    assert again.rally == plan.rally


def test_wpl_round_trips_each_plan_kind():
    plan = parse_local_toml(PLAN_TOML, source="x.toml")
    for mission_type, items in (
        (M.MAV_MISSION_TYPE_MISSION, plan.mission),
        (M.MAV_MISSION_TYPE_FENCE, plan.fence),
        (M.MAV_MISSION_TYPE_RALLY, plan.rally),
    ):
        again = parse_wpl(format_wpl(items), source="x.waypoints")
        assert again.items(mission_type) == items


def test_local_metres_are_written_short_but_exact():
    plan = parse_local_toml(PLAN_TOML, source="x.toml")
    text = format_local_toml(plan)
    assert "x_m = 100.0" in text and "y_m = 40.0" in text
    assert "radius_m = 10.0" in text


@settings(max_examples=60, deadline=None)
@given(st.floats(-5000, 5000), st.floats(-5000, 5000))
def test_any_local_point_survives_the_toml_round_trip_exactly(x, y):
    item = parse_local_toml(
        f"[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n[[waypoints]]\nx_m = {x!r}\ny_m = {y!r}\n", source="p.toml"
    ).mission[1]
    written = format_local_toml(
        Plan(mission=(parse_local_toml("[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n", source="h").mission[0], item))
    )
    assert parse_local_toml(written, source="w.toml").mission[1] == item


def test_toml_without_home_asks_the_vehicle():
    asked = []

    def home():
        asked.append(True)
        return HOME

    plan = parse_local_toml("[[waypoints]]\nx_m = 10.0\ny_m = 0.0\n", source="a.toml", home=home)
    assert asked and plan.mission[0].x == round(HOME[0] * 1e7)
    with pytest.raises(PlanFileError, match=r"a.toml: home: is missing"):
        parse_local_toml("[[waypoints]]\nx_m = 10.0\ny_m = 0.0\n", source="a.toml")


BAD_TOML = {
    "unknown top key": (
        "[[waypoint]]\nx_m = 1\ny_m = 2\n",
        r"bad.toml: waypoint: unknown key \(did you mean 'waypoints'\?\)",
    ),
    "missing y": ("[[waypoints]]\nx_m = 1\n", r"bad.toml: waypoints\[0\]: y_m is missing"),
    "text for a number": ('[[waypoints]]\nx_m = "ten"\ny_m = 2\n', r"waypoints\[0\]\.x_m: must be a number"),
    "nan": ("[[waypoints]]\nx_m = nan\ny_m = 2\n", r"waypoints\[0\]\.x_m: nan is not a finite number"),
    "huge": ("[[waypoints]]\nx_m = 1e300\ny_m = 2\n", r"waypoints\[0\]\.x_m: .* not a finite number within"),
    "negative radius": (
        "[[obstacles]]\nx_m = 1\ny_m = 2\nradius_m = -3\n",
        r"obstacles\[0\]\.radius_m: must be positive",
    ),
    "zero radius": ("[[obstacles]]\nx_m = 1\ny_m = 2\nradius_m = 0\n", r"obstacles\[0\]\.radius_m: must be positive"),
    "polygon of two": (
        "[[fence.polygons]]\nvertices_m = [[0, 0], [1, 1]]\n",
        r"fence\.polygons\[0\]\.vertices_m: a polygon needs at least 3 vertices",
    ),
    "bad vertex": (
        "[[fence.polygons]]\nvertices_m = [[0, 0], [1, 1], [2]]\n",
        r"fence\.polygons\[0\]\.vertices_m\[2\]: must be \[x_m, y_m\]",
    ),
    "bad kind": ('[[waypoints]]\nkind = "jump"\nx_m = 1\ny_m = 2\n', r"waypoints\[0\]\.kind: must be one of"),
    "typo in a waypoint": (
        "[[waypoints]]\nx_m = 1\ny_m = 2\naccept_m = 3\n",
        r"waypoints\[0\]\.accept_m: unknown key \(did you mean 'acceptance_radius_m'\?\)",
    ),
    "not toml": ("[[waypoints]\nx_m = 1\n", r"bad\.toml: not TOML: .*line 4"),
    "home out of range": ("[home]\nlat_deg = 95\nlon_deg = 8\n", r"home\.lat_deg: 95.0 is not a finite number within"),
    "negative hold": ("[[waypoints]]\nx_m = 1\ny_m = 2\nhold_s = -1\n", r"waypoints\[0\]\.hold_s: must be >= 0"),
}


@pytest.mark.parametrize("case", list(BAD_TOML), ids=list(BAD_TOML))
def test_malformed_toml_names_the_key(case):
    text, message = BAD_TOML[case]
    if "[home]" not in text:
        text = "[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n" + text
    with pytest.raises(PlanFileError, match=message):
        parse_local_toml(text, source="bad.toml")


WPL_GOOD = (
    "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.2667\t8.6667\t0\t1\n1\t0\t3\t16\t0\t5\t0\t0\t47.26706\t8.66723\t0\t1\n"
)


def test_malformed_wpl_names_the_line():
    for text, message in (
        ("QGC WPL 100\n", r"w.waypoints:1: not a QGC WPL 110 file"),
        (WPL_GOOD + "2\t0\t3\t16\t0\t0\t0\n", r"w.waypoints:4: expected 12 columns"),
        (
            WPL_GOOD + "2\t0\t3\t16\t0\t0\t0\t0\tabc\t8.6\t0\t1\n",
            r"w.waypoints:4: column 9 \(latitude\) must be a number",
        ),
        (
            WPL_GOOD + "2\t0\t3\t16\t0\t0\t0\t0\t47\t8.6\t0\t1.5\n",
            r"w.waypoints:4: column 12 \(autocontinue\) must be a whole",
        ),
        (WPL_GOOD + "2\t0\t3\t16\t0\t0\t0\t0\t95\t8.6\t0\t1\n", r"w.waypoints:4: latitude 95 deg is outside"),
        (WPL_GOOD + "2\t0\t3\t16\t0\t0\t0\t0\tnan\t8.6\t0\t1\n", r"w.waypoints:4: latitude nan"),
        (WPL_GOOD + "2\t0\t0\t5004\t0\t0\t0\t0\t47.2\t8.6\t0\t1\n", r"w.waypoints:4: command 5004 is a fence"),
    ):
        with pytest.raises(PlanFileError, match=message):
            parse_wpl(text, source="w.waypoints")


def test_checks_name_the_line_of_a_bad_fence_item():
    text = (
        "QGC WPL 110\n0\t0\t0\t5004\t10\t0\t0\t0\t47.2667\t8.6667\t0\t1\n"
        "1\t0\t0\t5004\t-2\t0\t0\t0\t47.2668\t8.6667\t0\t1\n"
    )
    plan = parse_wpl(text, source="f.waypoints")
    with pytest.raises(PlanFileError, match=r"f.waypoints:3: circle radius -2 m must be positive"):
        check_items(plan, M.MAV_MISSION_TYPE_FENCE, source="f.waypoints")
    text = (
        "QGC WPL 110\n0\t0\t0\t5002\t3\t0\t0\t0\t47.2667\t8.6667\t0\t1\n"
        "1\t0\t0\t5002\t3\t0\t0\t0\t47.2668\t8.6667\t0\t1\n"
    )
    with pytest.raises(PlanFileError, match=r"f.waypoints:2: polygon of 3 vertices is not followed by 2 more"):
        check_items(parse_wpl(text, source="f.waypoints"), M.MAV_MISSION_TYPE_FENCE, source="f.waypoints")


def _qgc(**overrides):
    data = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "plannedHomePosition": [47.2667, 8.6667, 0],
            "items": [
                {
                    "type": "SimpleItem",
                    "command": 16,
                    "frame": 3,
                    "autoContinue": True,
                    "params": [0, 5, 0, None, 47.2670, 8.6672, 0],
                }
            ],
        },
        "geoFence": {
            "polygons": [
                {"inclusion": False, "version": 1, "polygon": [[47.2671, 8.6671], [47.2672, 8.6671], [47.2672, 8.6673]]}
            ],
            "circles": [{"inclusion": True, "version": 1, "circle": {"center": [47.2667, 8.6667], "radius": 300}}],
        },
        "rallyPoints": {"points": [[47.2666, 8.6666, 0]]},
    }
    for key, value in overrides.items():
        section, _, field = key.partition("__")
        if field:
            data[section][field] = value
        else:
            data[section] = value
    return json.dumps(data)


def test_qgc_plan_reads_what_qgroundcontrol_writes():
    plan = parse_qgc_plan(_qgc(), source="p.plan")
    assert [i.command for i in plan.mission] == [16, 16]
    assert math.isnan(plan.mission[1].param4)  # null: QGroundControl's NaN
    assert plan.mission[1].param2 == 5.0 and plan.mission[1].frame == 3
    assert [i.command for i in plan.fence] == [5002, 5002, 5002, 5003]
    assert plan.fence[3].param1 == 300.0
    assert len(plan.rally) == 1


def test_malformed_qgc_plan_names_the_key():
    for text, message in (
        ("{", r"p.plan:1: not JSON"),
        (_qgc(fileType="Mission"), r"p.plan: fileType: must be \"Plan\""),
        (
            _qgc(mission__items=[{"type": "ComplexItem", "complexItemType": "survey"}]),
            r"mission.items\[0\]: item type \"ComplexItem\" is not supported",
        ),
        (
            _qgc(mission__items=[{"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0]}]),
            r"mission.items\[0\].params: must hold 7 numbers",
        ),
        (_qgc(mission__plannedHomePosition=[95, 8, 0]), r"mission.plannedHomePosition\[0\]: latitude 95"),
        (
            _qgc(geoFence__circles=[{"circle": {"center": [47.2, 8.6], "radius": -1}}]),
            r"geoFence.circles\[0\].circle.radius: must be positive",
        ),
        (
            _qgc(geoFence__polygons=[{"polygon": [[47.2, 8.6], [47.3, 8.6]]}]),
            r"geoFence.polygons\[0\].polygon: a polygon needs at least 3 vertices",
        ),
        (
            _qgc(geoFence__polygons=[{"polygon": [[47.2, 8.6], [47.3, "x"], [47.3, 8.7]]}]),
            r"geoFence.polygons\[0\].polygon\[1\]\[1\]: must be a number",
        ),
    ):
        with pytest.raises(PlanFileError, match=message):
            parse_qgc_plan(text, source="p.plan")


def test_files_are_chosen_by_content_and_extension(tmp_path):
    plan = parse_local_toml(PLAN_TOML, source="x.toml")
    for name in ("a.waypoints", "a.txt", "a.plan", "a.toml"):
        save_plan(tmp_path / name, plan)
        assert load_plan(tmp_path / name).mission[:4] == plan.mission[:4]
    (tmp_path / "wpl.plan").write_text(format_wpl(plan.mission))  # content wins over a wrong extension
    assert load_plan(tmp_path / "wpl.plan").mission == plan.mission
    with pytest.raises(PlanFileError, match="unknown plan format"):
        save_plan(tmp_path / "a.kml", plan)
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(PlanFileError, match=r"binary\.toml: not a text file"):
        load_plan(tmp_path / "binary.toml")
    with pytest.raises(PlanFileError, match="cannot read"):
        load_plan(tmp_path / "missing.toml")


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_garbage_files_give_a_plan_file_error_and_nothing_else(data):
    text = data.decode("utf-8", errors="replace")
    for kind in ("wpl", "qgc", "toml"):
        for prefix in ("", "QGC WPL 110\n", "{"):
            try:
                plan = parse_plan(prefix + text, source="g", kind=kind, home=lambda: HOME)
                for mission_type in (0, 1, 2):
                    check_items(plan, mission_type, source="g")
            except PlanFileError:
                pass


def test_parameter_files_read_mavproxy_and_mission_planner_layouts():
    values = parse_params(
        "# saved\nNAV_NOGO_RAD 0.7853982\nCTL_R,2.5\n\nSAIL_MAX_RAD   1.5707964  # float32(pi/2)\n", source="p.parm"
    )
    assert values == {"NAV_NOGO_RAD": 0.7853982, "CTL_R": 2.5, "SAIL_MAX_RAD": 1.5707964}
    assert parse_params(format_params(values), source="again") == values
    for text, message in (
        ("NAV_NOGO_RAD\n", r"p.parm:1: expected 'NAME VALUE'"),
        ("A 1\nNAV_NOGO_RAD x\n", r"p.parm:2: NAV_NOGO_RAD: 'x' is not a number"),
        ("A 1\nA 2\n", r"p.parm:2: A is given twice"),
        ("A nan\n", r"p.parm:1: A: nan is not"),
        ("THIS_NAME_IS_FAR_TOO_LONG 1\n", r"p.parm:1: .* is not a parameter name"),
    ):
        with pytest.raises(ParamFileError, match=message):
            parse_params(text, source="p.parm")


def test_a_downloaded_float32_parameter_is_written_so_it_reads_back_the_same():
    from groundstation.client import float32

    value = float32(math.pi / 2)
    assert float32(parse_params(format_params({"SAIL_MAX_RAD": value}), source="s")["SAIL_MAX_RAD"]) == value


def test_item_numbers_must_count_up():
    plan = Plan(
        mission=(
            MissionItem(seq=0, frame=0, command=16, x=472667000, y=86667000),
            MissionItem(seq=2, frame=3, command=16, x=472667000, y=86667000),
        )
    )
    with pytest.raises(PlanFileError, match="item numbers must count up"):
        check_items(plan, M.MAV_MISSION_TYPE_MISSION, source="m")


def test_hostile_plan_files_are_refused_by_name(tmp_path):
    for text, message in (
        (
            _qgc(geoFence__polygons=[{"inclusion": "false", "polygon": [[47.2, 8.6], [47.3, 8.6], [47.3, 8.7]]}]),
            r"geoFence.polygons\[0\].inclusion: must be true or false, got \"false\"",
        ),
        (
            _qgc(geoFence__circles=[{"inclusion": 0, "circle": {"center": [47.2, 8.6], "radius": 5}}]),
            r"geoFence.circles\[0\].inclusion: must be true or false, got 0",
        ),
        ('{"fileType": "Plan", "fileType": "Plan"}', r"key 'fileType' is given twice"),
        ("[" * 100000 + "]" * 100000, r"nested too deeply|must be an object"),
        (
            _qgc(
                mission__items=[
                    {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 1e308, 8.6, 0]}
                ]
            ),
            r"mission.items\[0\].params\[4\]: 1e\+308 does not fit MISSION_ITEM_INT",
        ),
    ):
        with pytest.raises(PlanFileError, match=message):
            parse_qgc_plan(text, source="p.plan")
    for text, message in (
        (
            "[home]\nlat_deg = 47.2\nlon_deg = 8.6\n[[waypoints]]\nkind = [1]\nx_m = 1\ny_m = 2\n",
            r"waypoints\[0\].kind: must be one of",
        ),
        ("[home]\nlat_deg = 90\nlon_deg = 8.6\n", r"home.lat_deg: 90.0 is not a finite number within"),
    ):
        with pytest.raises(PlanFileError, match=message):
            parse_local_toml(text, source="t.toml")
    bom = tmp_path / "bom.waypoints"
    bom.write_bytes(b"\xef\xbb\xbf" + WPL_GOOD.encode())
    assert len(load_plan(bom).mission) == 2
    toml_bom = tmp_path / "bom.toml"
    toml_bom.write_bytes(b"\xef\xbb\xbf[home]\nlat_deg = 47.2\nlon_deg = 8.6\n")
    assert len(load_plan(toml_bom).mission) == 1
    for special in ("/dev/zero", "/dev/null"):
        with pytest.raises(PlanFileError, match="not a regular file"):
            load_plan(special)
    fifo = tmp_path / "pipe.plan"
    import os

    os.mkfifo(fifo)
    with pytest.raises(PlanFileError, match="not a regular file"):
        load_plan(fifo)
    (tmp_path / "plan.xyz").write_text("[home]\nlat_deg = 47.2\nlon_deg = 8.6\n")
    with pytest.raises(PlanFileError, match="unknown plan format"):
        load_plan(tmp_path / "plan.xyz")


def test_a_failed_download_write_leaves_nothing_behind_and_files_are_readable(tmp_path):
    import os
    import stat

    plan = parse_local_toml(PLAN_TOML, source="x.toml")
    (tmp_path / "taken.plan").mkdir()
    with pytest.raises(PlanFileError, match="cannot write"):
        save_plan(tmp_path / "taken.plan", plan)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.plan"]
    save_plan(tmp_path / "ok.plan", plan)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE((tmp_path / "ok.plan").stat().st_mode) == 0o666 & ~umask


def test_parameter_files_refuse_what_no_vehicle_takes():
    for text, message in (
        ("A 1_0\n", r"A: '1_0' is not a number"),
        ("A 1e39\n", r"A: 1e39 does not fit"),
        ("A inf\n", r"A: inf is not a finite number"),
    ):
        with pytest.raises(ParamFileError, match=message):
            parse_params(text, source="p.parm")
    written = format_params({"A": 1.0, "B": math.nan})
    assert parse_params(written, source="again") == {"A": 1.0}  # the NaN is a comment, not restored
    assert "# B" in written
