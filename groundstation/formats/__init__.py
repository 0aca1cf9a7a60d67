"""Plan files, chosen by extension and content: QGC WPL 110 (`.waypoints`, `.txt`),
QGroundControl `.plan` (JSON) and the local-metres TOML (`.toml`)."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from groundstation.formats.local_toml import HomeProvider, format_local_toml, parse_local_toml
from groundstation.formats.qgc_plan import format_qgc_plan, parse_qgc_plan
from groundstation.formats.wpl import HEADER, format_wpl, parse_wpl
from groundstation.plan import Plan, PlanFileError
from sailcommon.mavlink_setup import mavlink as M

__all__ = [
    "read_text_file",
    "load_plan",
    "parse_plan",
    "format_plan",
    "save_plan",
    "file_kind",
    "PlanFileError",
    "HomeProvider",
]

_BY_SUFFIX = {".waypoints": "wpl", ".txt": "wpl", ".plan": "qgc", ".toml": "toml"}
MAX_FILE_BYTES = 16 * 1024 * 1024


def file_kind(path: Path, text: str | None = None) -> str:
    """'wpl', 'qgc' or 'toml': the content decides when it is unmistakable, else the extension."""
    if text is not None:
        head = text.lstrip("\ufeff \t\r\n")
        if head.startswith(HEADER):
            return "wpl"
        if head.startswith("{"):
            return "qgc"
    kind = _BY_SUFFIX.get(path.suffix.lower())
    if kind is None:
        raise PlanFileError(
            f"{path}: unknown plan format: use .waypoints or .txt (QGC WPL 110), .plan "
            "(QGroundControl) or .toml (local metres)"
        )
    return kind


def parse_plan(text: str, *, source: str, kind: str, home: HomeProvider | None = None) -> Plan:
    if kind == "wpl":
        return parse_wpl(text, source=source)
    if kind == "qgc":
        return parse_qgc_plan(text, source=source)
    return parse_local_toml(text, source=source, home=home)


def read_text_file(path: Path, *, what: str = "a plan") -> str:
    """A regular file's text (UTF-8, a byte-order mark allowed), at most MAX_FILE_BYTES; PlanFileError else."""
    try:
        if not stat.S_ISREG(path.stat().st_mode):  # a FIFO would block, a device never ends
            raise PlanFileError(f"{path}: not a regular file")
        with path.open("rb") as file:
            data = file.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise PlanFileError(f"{path}: cannot read: {err.strerror or err}") from None
    if len(data) > MAX_FILE_BYTES:
        raise PlanFileError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB: not {what}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise PlanFileError(f"{path}: not a text file ({err.reason} at byte {err.start})") from None


def load_plan(path: str | Path, *, home: HomeProvider | None = None) -> Plan:
    path = Path(path)
    text = read_text_file(path)
    return parse_plan(text, source=str(path), kind=file_kind(path, text), home=home)


def format_plan(plan: Plan, *, kind: str, mission_type: int) -> str:
    if kind == "wpl":
        return format_wpl(plan.items(mission_type))
    if kind == "qgc":
        return format_qgc_plan(plan)
    return format_local_toml(plan)


def save_plan(path: str | Path, plan: Plan, *, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> str:
    """Write the plan in the format the file name asks for (atomically); -> the format's kind."""
    path = Path(path)
    kind = file_kind(path)
    text = format_plan(plan, kind=kind, mission_type=mission_type)
    directory = path.parent if str(path.parent) else Path(".")
    temporary: str | None = None
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}-", dir=directory)
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # as any file the user writes (mkstemp makes it private)
        os.replace(temporary, path)
        temporary = None
    except OSError as err:
        raise PlanFileError(f"{path}: cannot write: {err.strerror or err}") from None
    finally:
        if temporary is not None:
            Path(temporary).unlink(missing_ok=True)
    return kind
