"""One BLAS thread: numpy's and scipy's OpenBLAS start a pool of threads a core, which the vehicle's small
matrices (a planner's 10 x 10 Hessians, eigh, a few products) gain nothing from, and whose wake-ups cost.

Measured (issue 23, benchmarks/planner_in_vehicle.py, on 2 cores): with the pool, a first plan in the
channel took 106-113 ms now and then where the same request took 20 ms again (one in five runs); with one
thread, 20 ms every time, and re-plans 5-10 % faster. A sweep's workers (runner.sweep) are one run a core
for the same reason: 0.81-0.97 of linear scaling with the pools, 1.03-1.07 without.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

__all__ = ["BLAS_THREAD_VARIABLES", "one_blas_thread", "one_blas_thread_from_now"]

BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""what the pools read when a process loads them: set, they hold for the children it starts too"""

_KEPT: Any = None


def one_blas_thread_from_now() -> None:
    """For a process that is one vehicle or one run a core (the autopilot, a sweep's worker): this process's
    pools limited for good, and the variables set for the children it starts (a variable already set is the
    user's and stays)."""
    global _KEPT
    if _KEPT is None:
        for name in BLAS_THREAD_VARIABLES:
            os.environ.setdefault(name, "1")
        from threadpoolctl import threadpool_limits

        _KEPT = threadpool_limits(limits=1, user_api="blas")  # kept: the limits hold while it lives


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """The pools limited while the block runs (an in-process run inside someone else's program), then as
    they were."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
