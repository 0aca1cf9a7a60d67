"""Sweeps on Ray (the optional extra: pip install 'sailsitl[cluster]'): the same runs as the local pool,
one Ray task each, when an address is given.

Ray's sharp edges, and what is done about each (docs/scenarios.md, "Sweeps on a Ray cluster"):

- Joining a cluster by accident: Ray's own `ray.init()` joins any cluster it finds on the machine. This
  module is only used with an address, and "local" is passed through as Ray's "local": a private
  instance, started here and stopped at the end, never one already running.
- Token authentication (on by default in current Ray): the driver needs the cluster's token, in
  ~/.ray/auth_token, a file named by RAY_AUTH_TOKEN_PATH, or RAY_AUTH_TOKEN; Ray's refusal is passed on
  with its fix.
- Code on remote workers: the driver's own packages go with the job (runtime_env py_modules), so workers
  run the code that planned the sweep; the dependencies (numpy, casadi, ...) must be installed there.
- Usage statistics: a private instance started here has them off unless RAY_USAGE_STATS_ENABLED says
  otherwise; a cluster's own setting is its operator's.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import socket
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Future
from pathlib import Path
from typing import Any

__all__ = ["LOCAL", "PACKAGES", "RayError", "init_arguments", "ray_address", "ray_submitter"]

LOCAL = "local"
"""--address local: a private Ray instance on this machine, for this sweep only"""
_REACH_TIMEOUT_S = 5.0
_RETRIES = 1
PACKAGES = ("sailcommon", "sitl", "autopilot", "groundstation", "runner")
"""what a run imports of ours: shipped to a cluster's workers"""


class RayError(RuntimeError):
    """Ray is missing, or would not start or connect: the message says which and how to fix it."""


def ray_address(option: str | None, environ: Mapping[str, str]) -> str | None:
    """--address, else RAY_ADDRESS, else None: the local process pool (no Ray at all)."""
    if option is not None:
        return option.strip()
    return environ.get("RAY_ADDRESS", "").strip() or None


def init_arguments(address: str, *, workers: int | None) -> dict[str, Any]:
    """ray.init's arguments for this address. A private instance stays on loopback, sized to --workers;
    a cluster gets this driver's code with the job."""
    common: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING}
    if address == LOCAL:
        return common | {
            "address": LOCAL,
            "num_cpus": workers or os.cpu_count() or 1,
            "include_dashboard": False,
            "_node_ip_address": "127.0.0.1",
        }
    return common | {"address": address, "runtime_env": {"py_modules": [str(path) for path in package_paths()]}}


def _check_reachable(address: str) -> None:
    """A HOST:PORT nothing answers at is said at once (Ray itself waits two minutes for it)."""
    host, colon, port = address.rpartition(":")
    if not colon or "://" in address:
        return  # auto, local, ray://: Ray's own checks
    if not (port.isascii() and port.isdecimal() and 0 < int(port) < 65536):
        raise RayError(f"--address {address}: the port must be a number 1-65535, got {port!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=_REACH_TIMEOUT_S).close()
    except OSError as err:
        raise RayError(
            f"--address {address}: nothing answers there ({err.strerror or err}); is a Ray head running "
            f"(ray start --head --port {port})?"
        ) from None


def package_paths() -> list[Path]:
    return [Path(importlib.import_module(name).__file__ or "").parent for name in PACKAGES]


@contextlib.contextmanager
def ray_submitter(
    address: str, *, workers: int | None, job: Callable[[Any], dict[str, Any]]
) -> Iterator[Callable[[Any], Future[dict[str, Any]]]]:
    """Connected to (or, for "local", started) Ray: a function that submits job(argument) as one task and
    gives its future. Disconnected (or stopped) on the way out, whatever happened."""
    try:
        import ray
    except ImportError:
        raise RayError(
            f"--address {address} runs the sweep on Ray, which is not installed: pip install 'sailsitl[cluster]'"
        ) from None
    if ray.is_initialized():
        raise RayError("Ray is already initialised in this process: a sweep connects on its own")
    if address == LOCAL:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    _check_reachable(address)
    try:
        ray.init(**init_arguments(address, workers=workers))
    except Exception as err:  # ConnectionError, AuthenticationError, ValueError for a bad address
        raise RayError(f"--address {address}: Ray would not start or connect: {type(err).__name__}: {err}") from None
    try:
        # A run is pure, so a run lost with its worker or node may run again, once: a node lost is
        # covered, and a run that kills its worker itself is not run four times (Ray's default retries
        # 3). Runs that raised are not retried: those are rows with their reason.
        remote = ray.remote(num_cpus=1, max_retries=_RETRIES)(job)
        yield lambda argument: remote.remote(argument).future()
    finally:
        ray.shutdown()
