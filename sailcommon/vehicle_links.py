"""Where the running vehicles on this machine take ground-station messages, so a second ground station finds
one when the usual listening port (udpin:127.0.0.1:14550) is already taken, e.g. by `groundstation watch`.

Each autopilot writes a small JSON file (its system id, its ground-station link address, its process id) in
this user's runtime directory while it runs, and removes it when it stops. A file whose process is gone (an
autopilot killed with -9) is passed over.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path

from sailcommon.atomic_file import write_atomically

__all__ = ["VehicleLink", "links_directory", "publish", "unpublish", "running_vehicles"]


@dataclasses.dataclass(frozen=True, slots=True)
class VehicleLink:
    system_id: int
    host: str
    port: int
    pid: int


def links_directory() -> Path:
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        return Path(runtime) / "sailsitl"
    return Path(tempfile.gettempdir()) / f"sailsitl-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


def _path(system_id: int, pid: int, directory: Path | None) -> Path:
    return (directory or links_directory()) / f"vehicle-sysid{system_id}-pid{pid}.json"


def publish(link: VehicleLink, *, directory: Path | None = None) -> Path | None:
    """Write the vehicle's file; None when it cannot be written (then it cannot be found, nothing else)."""
    host = "127.0.0.1" if link.host in ("0.0.0.0", "") else link.host
    path = _path(link.system_id, link.pid, directory)
    try:
        write_atomically(path, json.dumps(dataclasses.asdict(dataclasses.replace(link, host=host))))
    except OSError:
        return None
    return path


def unpublish(path: Path | None) -> None:
    if path is not None:
        path.unlink(missing_ok=True)


def running_vehicles(*, directory: Path | None = None) -> list[VehicleLink]:
    """The vehicles whose processes still run, by system id; a file that is not one of ours is passed over."""
    found = []
    for path in sorted((directory or links_directory()).glob("vehicle-sysid*-pid*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            link = VehicleLink(int(data["system_id"]), str(data["host"]), int(data["port"]), int(data["pid"]))
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if _alive(link.pid):
            found.append(link)
    return sorted(found, key=lambda link: (link.system_id, link.pid))


def _alive(pid: int) -> bool:
    if pid <= 0:  # 0 and negatives name process groups, not a process
        return False
    try:
        os.kill(pid, 0)
    except PermissionError:  # another user's process
        return True
    except (OSError, OverflowError, ValueError):
        return False
    return True
