"""sailcommon.threads: one BLAS thread while an in-process run lasts, the caller's pools as they were after."""

from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_info

from sailcommon.threads import one_blas_thread


def _blas_threads() -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_the_pools_are_one_thread_inside_and_as_they_were_after():
    np.linalg.eigh(np.eye(3))  # numpy's BLAS loaded
    before = _blas_threads()
    assert before
    with one_blas_thread():
        assert set(_blas_threads()) == {1}
    assert _blas_threads() == before


def test_an_in_process_run_leaves_the_callers_pools_as_they_were():
    from runner.in_process import run_in_process
    from runner.scenario import load_scenario

    before = _blas_threads()
    run_in_process(
        load_scenario(Path(__file__).parents[1] / "scenarios/paper/with_wind.toml").with_changes(planner="baseline")
    )
    assert _blas_threads() == before
