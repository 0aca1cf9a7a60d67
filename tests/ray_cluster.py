"""For the Ray tests: start a one-node Ray cluster on loopback, run commands against it, stop it.

    python tests/ray_cluster.py WORKDIR --run "COMMAND {address}" [--run ...]

Each command's "{address}" becomes the head's HOST:PORT. The head gets a free port, 2 CPUs, a token of
its own (RAY_AUTH_TOKEN, as a cluster's operator would give it) and usage statistics off; it is stopped
by its PID, whatever happened. WORKDIR/results.json: each command's exit code. Run inside a network
namespace of its own (`unshare -n`, lo brought up here) nothing of Ray's can be reached from outside
this machine: Ray 2.61's GCS and raylet listen on every interface even with --node-ip-address 127.0.0.1.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

_START_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("workdir", type=Path)
    parser.add_argument("--run", action="append", default=[])
    parser.add_argument("--lo-up", action="store_true", help="bring up lo first (a fresh network namespace)")
    args = parser.parse_args()
    if args.lo_up:
        subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    os.environ.pop("RAY_ADDRESS", None)
    port = free_port()
    ray = Path(sys.executable).with_name("ray")
    log = (args.workdir / "head.log").open("w")
    head = subprocess.Popen(
        [
            str(ray),
            "start",
            "--head",
            "--block",
            f"--port={port}",
            "--node-ip-address=127.0.0.1",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--temp-dir={args.workdir / 'ray'}",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # the test's timeout: stop the head on the way out
    results = []
    try:
        _wait_until_up(head, args.workdir / "head.log")
        address = f"127.0.0.1:{port}"
        for command in args.run:
            done = subprocess.run(shlex.split(command.replace("{address}", address)), check=False)
            results.append(done.returncode)
    finally:
        head.terminate()
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()
        (args.workdir / "results.json").write_text(json.dumps(results))
    return 0


def _wait_until_up(head: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + _START_TIMEOUT_S
    while "Ray runtime started" not in log.read_text(errors="replace"):
        if head.poll() is not None:
            raise SystemExit(f"the Ray head exited ({head.returncode}): {log.read_text(errors='replace')[-2000:]}")
        if time.monotonic() > deadline:
            raise SystemExit(f"the Ray head did not start in {_START_TIMEOUT_S:g} s")
        time.sleep(0.2)


if __name__ == "__main__":
    sys.exit(main())
