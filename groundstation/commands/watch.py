"""`groundstation status` and `watch`: the vehicle's telemetry once, or live with its events."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from groundstation.client import GroundStation, GroundStationError
from groundstation.commands.common import Failure, add_command, session, vehicle_home
from groundstation.status import (
    TRAFFIC_COLUMNS,
    AisTargets,
    Status,
    format_status,
    format_traffic,
    snapshot,
    status_json,
    traffic_rows,
)
from sailcommon.cliutil import number
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import mavlink as M

if TYPE_CHECKING:
    from rich.table import Table

_STATUS_MESSAGES = (
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "ATTITUDE",
    "WIND",
    "MISSION_CURRENT",
    "SYS_STATUS",
    "HOME_POSITION",
    "VFR_HUD",
)


def add_parsers(commands: Any) -> None:
    status = add_command(
        commands,
        "status",
        "print one snapshot: mode, position, heading, speed, winds, waypoint, tack, last text, link, AIS traffic",
    )
    status.add_argument("--json", action="store_true", help="one JSON object")
    watch = add_command(commands, "watch", "a live view of the same, with events as they come (Ctrl-C ends it)")
    watch.add_argument(
        "--json",
        action="store_true",
        help="one JSON object per line: a status every second, each event as it comes (the default when the "
        "output is not a terminal: a pipe or a file gets lines, not a live view's escape codes)",
    )
    watch.add_argument(
        "--duration",
        type=number("--duration", minimum=0, exclusive=True),
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    watch.add_argument(
        "--rerun",
        metavar="SINK",
        help="also record the map and plots for the Rerun viewer: save:FILE.rrd, spawn or connect:URL "
        "(docs/recording.md)",
    )


def _snapshot(gcs: GroundStation, ais: AisTargets | None = None) -> Status:
    texts = gcs.statustexts
    return snapshot(
        gcs.last,
        now_s=time.monotonic(),
        heard_s=gcs.last_heard_s,
        vehicle_type=gcs.vehicle_type,
        autopilot=gcs.autopilot,
        last_text=texts[-1] if texts else None,
        rate_hz=gcs.stats.rate_hz(),
        loss_percent=gcs.stats.loss_percent,
        ais=ais,
    )


def _listen_ais(gcs: GroundStation) -> AisTargets:
    """The AIS targets the vehicle forwards, from now on (and the one heard while connecting)."""
    ais = AisTargets()
    if "AIS_VESSEL" in gcs.last:
        ais.hear(gcs.last["AIS_VESSEL"], gcs.last_heard_s["AIS_VESSEL"])

    def listener(message: Any) -> None:
        if message.get_type() == "AIS_VESSEL":
            # poll() stamps the message before its listeners hear it: the snapshot's clock.
            ais.hear(message, gcs.last_heard_s["AIS_VESSEL"])

    gcs.listeners.append(listener)
    return ais


def traffic_table(status: Status) -> Table | None:
    """The Traffic table for the live view (rich); None when no target is known."""
    from rich.table import Table

    rows = traffic_rows(status)
    if not rows:
        return None
    table = Table(title="Traffic", title_justify="left")
    for i, heading in enumerate(TRAFFIC_COLUMNS):
        table.add_column(heading, justify="left" if i < 3 else "right")
    for row, target in zip(rows, status.targets, strict=True):
        table.add_row(*row, style="bold" if target.closing else None)
    return table


def _request_home(gcs: GroundStation) -> None:
    gcs.send(
        gcs.link.command_long_encode(
            gcs.target_system,
            gcs.target_component,
            M.MAV_CMD_REQUEST_MESSAGE,
            0,
            M.MAVLINK_MSG_ID_HOME_POSITION,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )


def _status(args: argparse.Namespace) -> int:
    with session(args) as gcs:
        ais = _listen_ais(gcs)
        _request_home(gcs)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and not all(kind in gcs.last for kind in _STATUS_MESSAGES):
            gcs.poll()
        end = time.monotonic() + 0.3  # a little longer for the link figures
        while time.monotonic() < end:
            gcs.poll()
        state = _snapshot(gcs, ais)
        if args.json:
            print(status_json(state, system=gcs.target_system))
        else:
            print(f"system {gcs.target_system} on {gcs.transport.describe()}")
            for label, value in format_status(state):
                print(f"  {label:<14} {value}")
            for line in format_traffic(state):
                print(f"  {line}")
        return 0


def _events(gcs: GroundStation, emit: Callable[[str, dict[str, Any]], None]) -> None:
    """Turn messages into events: texts, mode and arming changes, waypoints reached."""
    previous: dict[str, Any] = {}

    def listener(message: Any) -> None:
        kind = message.get_type()
        if kind == "STATUSTEXT":
            severity = M.enums["MAV_SEVERITY"].get(int(message.severity))
            emit(
                "text",
                {
                    "severity": severity.name.removeprefix("MAV_SEVERITY_") if severity else message.severity,
                    "text": gcs.statustexts[-1],
                },
            )
        elif kind == "MISSION_ITEM_REACHED":
            emit("reached", {"seq": int(message.seq), "text": f"reached waypoint #{message.seq}"})
        elif kind == "HEARTBEAT":
            mode, armed = gcs.mode(), gcs.armed()
            if previous.get("mode") not in (None, mode):
                emit("mode", {"mode": mode, "text": f"mode {previous['mode']} -> {mode}"})
            if previous.get("armed") not in (None, armed):
                emit("armed", {"armed": armed, "text": "armed" if armed else "disarmed"})
            previous.update(mode=mode, armed=armed)

    gcs.listeners.append(listener)


def _start_recording(gcs: GroundStation, sink: str) -> Any:
    from groundstation.recording import GroundStationRecording
    from sailcommon.recording import Recorder, RecordingError

    try:
        recording = GroundStationRecording(
            Recorder(
                sink,
                application_id="sailsitl",
                properties={"system_id": gcs.target_system, "link": gcs.transport.describe()},
            )
        )
    except RecordingError as err:
        raise Failure(f"groundstation: {err}", 2) from None
    try:
        home = vehicle_home(gcs, instead="")
        try:  # our vehicle's default acceptance radius; other vehicles' circles get 5 m
            default = gcs.get_parameter("NAV_ACCEPT_M", timeout_s=2.0)
        except GroundStationError:
            default = 5.0
        recording.plans(
            mission=gcs.download(),
            fence=gcs.download(mission_type=M.MAV_MISSION_TYPE_FENCE),
            home=LocalFrame(*home),
            default_radius_m=default,
        )
    except (Failure, GroundStationError):
        pass  # no home or no plans to draw: the boat, its winds and plots still are
    gcs.listeners.append(
        lambda message: recording.update(gcs, _snapshot(gcs)) if message.get_type() == "GLOBAL_POSITION_INT" else None
    )
    return recording


def _watch(args: argparse.Namespace) -> int:
    with session(args) as gcs:
        deadline = math.inf if args.duration is None else time.monotonic() + args.duration
        recording = _start_recording(gcs, args.rerun) if args.rerun else None
        try:
            ais = _listen_ais(gcs)
            _request_home(gcs)
            if not args.json and sys.stdout.isatty():
                return _watch_live(gcs, deadline, ais, recording)

            def emit(kind: str, data: dict[str, Any]) -> None:
                print(json.dumps({"type": "event", "event": kind, **data}, default=str), flush=True)
                if recording is not None:
                    recording.text(gcs, str(data.get("text", kind)), warning=data.get("severity") in _WARNINGS)

            _events(gcs, emit)
            next_status = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                gcs.poll(0.05)
                if time.monotonic() >= next_status:
                    next_status += 1.0
                    print(status_json(_snapshot(gcs, ais), type="status", system=gcs.target_system), flush=True)
            return 0
        except KeyboardInterrupt:
            return 0
        finally:
            if recording is not None:
                recording.close()


_WARNINGS = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING")


def _watch_live(gcs: GroundStation, deadline: float, ais: AisTargets, recording: Any = None) -> int:
    from rich.console import Console, Group, RenderableType
    from rich.live import Live
    from rich.table import Table

    console = Console()

    def emit(kind: str, data: dict[str, Any]) -> None:
        stamp = time.strftime("%H:%M:%S")
        style = {"text": "", "reached": "green", "mode": "cyan", "armed": "yellow"}[kind]
        console.print(
            f"[dim]{stamp}[/dim] [{style}]{data['text']}[/{style}]" if style else f"[dim]{stamp}[/dim] {data['text']}",
            highlight=False,
        )
        if recording is not None:
            recording.text(gcs, str(data["text"]), warning=data.get("severity") in _WARNINGS)

    _events(gcs, emit)

    def table() -> RenderableType:
        state = _snapshot(gcs, ais)
        view = Table(
            title=f"system {gcs.target_system} on {gcs.transport.describe()}", show_header=False, title_justify="left"
        )
        view.add_column(style="bold")
        view.add_column()
        for label, value in format_status(state):
            view.add_row(label, value)
        traffic = traffic_table(state)
        return view if traffic is None else Group(view, traffic)

    with Live(table(), console=console, refresh_per_second=4, transient=False) as live:
        next_draw = 0.0
        while time.monotonic() < deadline:
            gcs.poll(0.05)
            if time.monotonic() >= next_draw:
                next_draw = time.monotonic() + 0.25
                live.update(table())
    return 0


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {"status": _status, "watch": _watch}
