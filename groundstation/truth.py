"""The simulator's truth beside the vehicle's belief, for runs the project starts itself (the demo,
later the scenario runner): a thread subscribes to `sitl --truth-port` and records the true pose,
true wind and actuator angles into a recording with the vehicle's recording id, so the viewer shows
both in one map (world/map/truth/...) and in the same plots (truth/<name>)."""

from __future__ import annotations

import math
import socket
import threading
from collections.abc import Sequence

from sailcommon.frames import compass_rad, wind_from_compass, yaw_ned_from_enu
from sailcommon.mavlink_setup import new_link
from sailcommon.recording import Recorder
from sailcommon.simlink import TRUTH_FIELDS, TRUTH_NAME

__all__ = ["TruthRecorder", "TruthRecording"]

_INDEX = {name: index for index, name in enumerate(TRUTH_FIELDS)}


class TruthRecorder:
    """Truth rows (sailcommon.simlink.TRUTH_FIELDS) into a recording. offset_xy_m: the simulator's home in
    the vehicle's local frame (its origin is its first GPS fix)."""

    def __init__(self, recorder: Recorder, *, offset_xy_m: tuple[float, float]) -> None:
        self.recorder = recorder
        self.offset_xy_m = offset_xy_m
        self.frames = 0

    def record(self, t_s: float, values: Sequence[float]) -> None:
        def value(name: str) -> float:
            return float(values[_INDEX[name]])

        x, y = value("pos_x") + self.offset_xy_m[0], value("pos_y") + self.offset_xy_m[1]
        wind = (value("wind_x"), value("wind_y"))
        speed, from_rad = wind_from_compass(wind)
        self.recorder.sample(
            t_s,
            x_m=x,
            y_m=y,
            yaw_rad=value("yaw"),
            true_wind_xy_m_s=wind,
            series={
                "truth/heading_deg": math.degrees(compass_rad(yaw_ned_from_enu(value("yaw")))),
                "truth/speed_m_s": math.hypot(value("vel_x"), value("vel_y")),
                "truth/heel_deg": math.degrees(value("roll")),
                "truth/rudder_deg": math.degrees(value("rudder")),
                "truth/sail_deg": math.degrees(value("sail")),
                "truth/true_wind_speed_m_s": speed,
                "truth/true_wind_from_deg": math.degrees(from_rad),
            },
        )
        self.frames += 1

    def close(self) -> None:
        self.recorder.close()


class TruthRecording(TruthRecorder):
    """Live: a thread subscribes to the simulator's truth stream and records every frame."""

    def __init__(self, recorder: Recorder, *, truth_address: tuple[str, int], offset_xy_m: tuple[float, float]) -> None:
        super().__init__(recorder, offset_xy_m=offset_xy_m)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.2)
        self._sock.sendto(b"subscribe", truth_address)  # any datagram subscribes (docs/protocol.md, section 2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="truth-recording", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        parser = new_link(system_id=255, component_id=0)
        while not self._stop.is_set():
            try:
                data, _ = self._sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            for message in parser.parse_buffer(data) or []:
                if message.get_type() == "DEBUG_FLOAT_ARRAY" and message.name.rstrip("\x00") == TRUTH_NAME:
                    self.record(message.time_usec * 1e-6, list(message.data))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._sock.close()
        super().close()
