"""A run in Rerun: one map in local metres (x East, y North) beside the key plots and a text log,
the layout every program that records uses (the vehicle now; the ground station's `watch --rerun`
and the scenario runner next).

Entity paths (docs/recording.md):

    world/map                      the y flip (Rerun's 2-D views draw y down), once, static
    world/map/boat/hull            the hull outline at each estimated pose
    world/map/boat/track           the track sailed so far
    world/map/wind/true, /apparent arrows at the boat, 1 m per m/s (blowing toward)
    world/map/plan/current         each plan as it is made (the newest drawn strongest)
    world/map/plan/previous        the plan it replaced, faint
    world/map/mission/waypoints    waypoints with their acceptance circles, static
    world/map/fence/...            fence zones, static
    world/map/traffic/vessels      other vessels where the vehicle predicts them, labelled by MMSI and part
    world/map/traffic/predicted    each vessel's predicted track (TRAFFIC_PREDICTION_S ahead)
    plots/<name>                   time series (degrees at this boundary, m/s, m, ms)
    log                            mode changes, tacks, every STATUSTEXT

The timeline is `sim_time`: the sensor time, so lockstep runs line up. Logging is buffered and
sent in columns (`send_columns`) every `flush_every` samples: one `rr.log` call costs 30-140 us,
a column of many rows about the same.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Recorder", "RecordingError", "parse_sink", "SINK_FORMS", "TIMELINE", "PLOTS"]

TIMELINE = "sim_time"
SINK_FORMS = (
    "save:FILE.rrd, spawn (start a viewer) or connect:URL (a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy)"
)
PLOTS = {
    "heading": ("heading_deg", "heading_ref_deg", "course_over_ground_deg", "truth/heading_deg"),
    "actuators": ("rudder_deg", "sail_deg", "truth/rudder_deg", "truth/sail_deg"),
    "motion": ("speed_m_s", "heel_deg", "cross_track_m", "truth/speed_m_s", "truth/heel_deg"),
    "wind": ("true_wind_speed_m_s", "true_wind_from_deg", "truth/true_wind_speed_m_s", "truth/true_wind_from_deg"),
    "planner": ("planner_solve_ms",),
}
TRAFFIC_PREDICTION_S = 60.0
"""how far ahead a vessel's predicted track is drawn (the planner's horizon)"""
_PART_COLOURS = {"give way": [230, 60, 60], "stand on": [240, 180, 40], "": [150, 150, 220]}
_HULL_M = np.array([[2.0, 0.0], [0.8, 0.75], [-2.0, 0.6], [-2.0, -0.6], [0.8, -0.75], [2.0, 0.0]])  # bow first


class RecordingError(ValueError):
    """A sink that cannot be used; the text says how to give one."""


def parse_sink(text: str) -> tuple[str, str | None]:
    """'save:FILE' -> ('save', FILE); 'spawn' -> ('spawn', None); 'connect:URL' -> ('connect', URL)."""
    kind, _, rest = text.partition(":")
    if kind == "save" and rest:
        return "save", rest
    if kind == "spawn" and not rest:
        return "spawn", None
    if kind == "connect":
        return "connect", rest or None
    raise RecordingError(f"{text!r} is not a Rerun sink: use {SINK_FORMS}")


def _blueprint() -> Any:
    import rerun.blueprint as rrb

    plots = [rrb.TimeSeriesView(origin=f"plots/{group}", name=group) for group in PLOTS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="world", name="map"),
                rrb.TextLogView(origin="log", name="log"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """One recording. Pure bookkeeping around Rerun's stream: nothing here reads a clock."""

    def __init__(
        self,
        sink: str,
        *,
        application_id: str,
        recording_id: str | None = None,
        properties: Mapping[str, Any] | None = None,
        flush_every: int = 200,
        boat_path: str = "world/map/boat",
        wind_path: str = "world/map/wind",
    ) -> None:
        """boat_path, wind_path: where the hull, track and winds go (the simulator's truth of the same run
        goes to world/map/truth/..., its plots to truth/<name>, beside the vehicle's belief)."""
        import rerun as rr

        self._rr = rr
        kind, target = parse_sink(sink)
        self.stream = rr.RecordingStream(application_id, recording_id=recording_id)
        blueprint = _blueprint()
        if kind == "save":
            assert target is not None
            path = Path(target)
            if path.parent and not path.parent.is_dir():
                raise RecordingError(f"cannot save the recording to {path}: no folder {path.parent}")
            self.stream.save(path, default_blueprint=blueprint)
        elif kind == "spawn":
            self.stream.spawn(default_blueprint=blueprint)  # the viewer serves on 127.0.0.1 only
        else:
            self.stream.connect_grpc(target, default_blueprint=blueprint)
        if properties:
            values: dict[str, Any] = {key: str(value) for key, value in properties.items()}
            self.stream.send_property("run", rr.AnyValues(**values))
        self.stream.log("world/map", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        for group, names in PLOTS.items():
            for name in names:
                self.stream.log(f"plots/{group}/{name}", rr.SeriesLines(names=name), static=True)
        self.flush_every = flush_every
        self.boat_path, self.wind_path = boat_path, wind_path
        # Each arrow says what it is: the vector points where the wind blows (people read "from", elsewhere).
        for kind in ("true", "apparent"):
            self.stream.log(
                f"{wind_path}/{kind}",
                rr.Arrows2D.from_fields(labels=[f"{kind} wind: arrow blows toward"], show_labels=False),
                static=True,
            )
        self._times: list[float] = []
        self._poses: list[tuple[float, float, float, float, float, float, float]] = []
        """x, y, yaw, true wind x, y, apparent wind x, y: plain floats per frame, turned into arrays per batch"""
        self._series: dict[str, tuple[list[float], list[float]]] = {}
        self._track: list[np.ndarray] = []
        self._fence_logged = False

    # -- static things -------------------------------------------------------------------------

    def mission(self, waypoints: Sequence[tuple[float, float, float]]) -> None:
        """(x_m, y_m, acceptance_radius_m) in order; logged static (the latest mission replaces it)."""
        rr = self._rr
        points = [(x, y) for x, y, _ in waypoints]
        self.stream.log(
            "world/map/mission/waypoints",
            rr.Points2D(points, radii=0.6, colors=[255, 200, 0], labels=[f"#{i + 1}" for i in range(len(points))]),
            static=True,
        )
        self.stream.log(
            "world/map/mission/acceptance",
            rr.LineStrips2D([_circle(x, y, r) for x, y, r in waypoints], colors=[255, 200, 0, 120]),
            static=True,
        )
        self.stream.log("world/map/mission/route", rr.LineStrips2D([points], colors=[255, 200, 0, 80]), static=True)

    def fence(
        self,
        *,
        circles: Iterable[tuple[float, float, float, bool]],
        polygons: Iterable[tuple[Sequence[tuple[float, float]], bool]],
    ) -> None:
        rr = self._rr
        exclusion, inclusion = [255, 60, 60], [60, 160, 255]
        strips, colors = [], []
        for x, y, radius, is_inclusion in circles:
            strips.append(_circle(x, y, radius))
            colors.append(inclusion if is_inclusion else exclusion)
        for vertices, is_inclusion in polygons:
            strips.append([*vertices, vertices[0]])
            colors.append(inclusion if is_inclusion else exclusion)
        if strips or self._fence_logged:  # an emptied fence clears what was drawn
            self.stream.log("world/map/fence", rr.LineStrips2D(strips, colors=colors, radii=0.15), static=True)
            self._fence_logged = True

    # -- what happens ----------------------------------------------------------------------------

    def sample(
        self,
        t_s: float,
        *,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        series: Mapping[str, float | None],
        true_wind_xy_m_s: tuple[float, float] | None = None,
        apparent_wind_xy_m_s: tuple[float, float] | None = None,
    ) -> None:
        """One frame of the vehicle: its pose (ENU yaw), the plot values, the winds (blowing toward)."""
        if not (math.isfinite(t_s) and math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(yaw_rad)):
            return
        true_x, true_y = true_wind_xy_m_s if true_wind_xy_m_s is not None else (math.nan, math.nan)
        apparent_x, apparent_y = apparent_wind_xy_m_s if apparent_wind_xy_m_s is not None else (math.nan, math.nan)
        self._times.append(t_s)
        self._poses.append((x_m, y_m, yaw_rad, true_x, true_y, apparent_x, apparent_y))
        for name, value in series.items():
            if value is not None and math.isfinite(value):
                times, values = self._series.setdefault(name, ([], []))
                times.append(t_s)
                values.append(float(value))
        if len(self._times) >= self.flush_every:
            self.flush()

    def sample_value(self, t_s: float, name: str, value: float) -> None:
        """One plot value at its own time (a plan's solve time), sent with the next batch."""
        if math.isfinite(t_s) and math.isfinite(value):
            times, values = self._series.setdefault(name, ([], []))
            times.append(t_s)
            values.append(float(value))

    def plan(self, t_s: float, xy_m: np.ndarray, *, previous: np.ndarray | None = None) -> None:
        rr = self._rr
        self.stream.set_time(TIMELINE, duration=t_s)
        self.stream.log("world/map/plan/current", rr.LineStrips2D([np.asarray(xy_m)], colors=[0, 230, 120], radii=0.25))
        if previous is not None:
            self.stream.log(
                "world/map/plan/previous", rr.LineStrips2D([np.asarray(previous)], colors=[0, 230, 120, 70], radii=0.1)
            )

    def traffic(self, t_s: float, vessels: Sequence[tuple[int, float, float, float, float, str]]) -> None:
        """The other vessels at t_s: (MMSI, x, y, vx, vy, the vehicle's part: "give way", "stand on" or ""),
        with their predicted tracks, coloured by the part (the vehicle gives way: red; stands on: amber)."""
        rr = self._rr
        self.stream.set_time(TIMELINE, duration=t_s)
        rows = [v for v in vessels if all(math.isfinite(value) for value in v[1:5])]
        colours = [_PART_COLOURS.get(part, _PART_COLOURS[""]) for *_, part in rows]
        self.stream.log(
            "world/map/traffic/vessels",
            rr.Points2D(
                [(x, y) for _, x, y, *_ in rows],
                radii=2.0,
                colors=colours,
                labels=[f"{mmsi} {part}".strip() for mmsi, *_, part in rows],
            ),
        )
        self.stream.log(
            "world/map/traffic/predicted",
            rr.LineStrips2D(
                [
                    [(x, y), (x + vx * TRAFFIC_PREDICTION_S, y + vy * TRAFFIC_PREDICTION_S)]
                    for _, x, y, vx, vy, _ in rows
                ],
                colors=colours,
                radii=0.3,
            ),
        )

    def text(self, t_s: float, text: str, *, level: str = "INFO") -> None:
        self.stream.set_time(TIMELINE, duration=t_s)
        self.stream.log("log", self._rr.TextLog(text, level=level))

    def flush(self) -> None:
        rr = self._rr
        self._flush_series()
        if not self._times:
            return
        times = rr.TimeColumn(TIMELINE, duration=np.array(self._times))
        poses = np.array(self._poses)
        cos, sin = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        hulls = np.stack(
            [
                poses[:, :1] + cos * _HULL_M[:, 0] - sin * _HULL_M[:, 1],
                poses[:, 1:2] + sin * _HULL_M[:, 0] + cos * _HULL_M[:, 1],
            ],
            axis=-1,
        )  # (frames, 6, 2)
        self.stream.send_columns(
            f"{self.boat_path}/hull",
            indexes=[times],
            columns=rr.LineStrips2D.columns(strips=hulls).partition([1] * len(hulls)),  # a 3-D array: 40x a list
        )
        for path, columns in ((f"{self.wind_path}/true", slice(3, 5)), (f"{self.wind_path}/apparent", slice(5, 7))):
            self.stream.send_columns(
                path, indexes=[times], columns=rr.Arrows2D.columns(origins=poses[:, :2], vectors=poses[:, columns])
            )
        # The track as it stands at the end of this batch: one polyline, so the map shows the whole way.
        self.stream.set_time(TIMELINE, duration=self._times[-1])
        self._track.append(poses[:, :2])
        track = np.concatenate(self._track)
        self._track = [track]
        self.stream.log(f"{self.boat_path}/track", rr.LineStrips2D([track], colors=[200, 200, 200], radii=0.08))
        self._times, self._poses = [], []

    def _flush_series(self) -> None:
        rr = self._rr
        for name, (series_times, values) in self._series.items():
            group = next((g for g, names in PLOTS.items() if name in names), "other")
            self.stream.send_columns(
                f"plots/{group}/{name}",
                indexes=[rr.TimeColumn(TIMELINE, duration=np.array(series_times))],
                columns=rr.Scalars.columns(scalars=np.array(values)),
            )
        self._series = {}

    def new_track(self) -> None:
        """The samples from now on draw a track of their own (an environment's next episode), not one joined to
        the last."""
        self.flush()
        self._track = []

    def close(self) -> None:
        self.flush()
        self.stream.flush()
        self.stream.disconnect()


def _circle(x: float, y: float, radius: float, segments: int = 48) -> list[tuple[float, float]]:
    angles = np.linspace(0.0, 2 * math.pi, segments + 1)
    return [(x + radius * math.cos(a), y + radius * math.sin(a)) for a in angles]
