"""Child processes the runner starts and always stops: started with their stdout read
by a thread (for the port lines they print at start), stderr kept in a file (for the
last lines when one dies), stopped by PID (SIGTERM, then SIGKILL)."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO

__all__ = ["Child", "ChildFailed", "start_child"]

# On Linux a child asks the kernel for SIGTERM when its parent dies (PR_SET_PDEATHSIG), so even a runner
# killed with SIGKILL leaves nothing running; set in a fresh interpreter before exec (a preexec_fn is not
# safe beside the runner's threads).
_DIE_WITH_PARENT = (
    "import ctypes, os, signal, sys\n"
    "ctypes.CDLL(None).prctl(1, signal.SIGTERM)\n"
    "if os.getppid() != int(sys.argv[1]):\n"
    "    sys.exit(1)\n"
    "os.execv(sys.argv[2], sys.argv[2:])\n"
)


class ChildFailed(RuntimeError):
    """A child that did not start, or died: the message names it and quotes its last stderr lines."""


class Child:
    def __init__(self, name: str, process: subprocess.Popen, stderr_path: Path) -> None:
        self.name = name
        self.process = process
        self.stderr_path = stderr_path

    @property
    def pid(self) -> int:
        return self.process.pid

    def exited(self) -> int | None:
        """The exit code, or None while it runs."""
        return self.process.poll()

    def stderr_tail(self, lines: int = 8) -> str:
        try:
            text = self.stderr_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.strip().splitlines()[-lines:])

    def failure(self, what: str) -> ChildFailed:
        tail = self.stderr_tail()
        return ChildFailed(f"{self.name} (pid {self.pid}) {what}" + (f"; its last words:\n{tail}" if tail else ""))

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM by PID, SIGKILL if it does not go; -> the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=timeout_s)
        if self.process.stdout is not None:
            self.process.stdout.close()
        return self.process.returncode


def start_child(
    name: str, command: list[str], patterns: dict[str, str], *, timeout_s: float = 60.0, directory: Path | None = None
) -> tuple[Child, dict[str, int]]:
    """Start `command`, wait until its stdout has matched every pattern (one int group each);
    -> (the child, {pattern name: value}). A child that exits or stays silent is stopped and raised.
    Its stderr goes to a file in `directory` (default: the temporary folder), which the caller removes."""
    if sys.platform == "linux":
        command = [sys.executable, "-c", _DIE_WITH_PARENT, str(os.getpid()), *command]
    stderr_file = tempfile.NamedTemporaryFile(  # noqa: SIM115 - closed below, kept for the child's last words
        "w", prefix=f"{name}-stderr-", suffix=".log", delete=False, dir=directory
    )
    with stderr_file:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=stderr_file, text=True)
    child = Child(name, process, Path(stderr_file.name))
    assert process.stdout is not None
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=_pump, args=(process.stdout, lines), daemon=True, name=f"{name}-stdout").start()
    found: dict[str, int] = {}
    deadline = time.monotonic() + timeout_s
    try:
        while len(found) < len(patterns):
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise child.failure(f"did not start within {timeout_s:g} s") from None
            if not line:
                process.wait(timeout=10)
                raise child.failure(f"exited at start with code {process.returncode}")
            for key, pattern in patterns.items():
                if match := re.search(pattern, line):
                    found[key] = int(match[1])
    except BaseException:
        child.stop()
        raise
    return child, found


def _pump(stream: IO[str], lines: queue.Queue[str]) -> None:
    try:
        for line in stream:
            lines.put(line)
    except (OSError, ValueError):  # closed under us at stop
        pass
    lines.put("")
