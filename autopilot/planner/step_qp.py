"""One step of the bounded planner's improvement: a small QP on the change of the courses.

    minimise    1/2 d' H d + g' d
    subject to  lower <= d <= upper          (each course in its box, no step over max_step_rad)
                c_i + J_i d >= target         (the clearances near an obstacle, linearised)

DAQP (a dual active-set solver for small dense QPs, in the casadi wheel) through preallocated buffers:
~0.1 ms for 30 courses and 60 clearance rows. Without the clearance rows a Newton step walks into the
obstacle it is pressed against (measured: a re-plan lying along a margin spent its whole iteration cap on
steps the clearance check refused); with them the step slides along it, as IPOPT's does.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from sailcommon.casadi_buffers import CasadiBuffers

__all__ = ["StepQP"]

_FEASIBILITY_M = 1e-6  # a step that breaks a row by more than this is no answer (an infeasible QP)


class StepQP:
    def __init__(self, variables: int, rows: int) -> None:
        solver = ca.conic(
            "bounded_planner_step",
            "daqp",
            {"h": ca.Sparsity.dense(variables, variables), "a": ca.Sparsity.dense(rows, variables)},
            {"error_on_fail": False},
        )
        self._call = CasadiBuffers(solver)
        self.variables, self.rows = variables, rows

    def step(
        self,
        hessian: np.ndarray,
        gradient: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        rows: np.ndarray,
        row_lower: np.ndarray,
    ) -> np.ndarray | None:
        """The step d (None when the QP has none, e.g. its rows contradict its bounds). hessian is made
        positive definite first: each eigenvalue's magnitude, bounded below (a saddle's negative
        curvature is a direction of descent too). Rows with row_lower = -inf are inactive."""
        if not (np.all(np.isfinite(hessian)) and np.all(np.isfinite(gradient)) and np.all(lower <= upper)):
            return None
        try:
            factor = np.linalg.cholesky(hessian)
            convex = hessian
            # The unconstrained minimiser, when it keeps every bound and row, is the QP's answer: no solve.
            newton = -np.linalg.solve(factor.T, np.linalg.solve(factor, gradient))
            if _keeps(newton, lower, upper, rows, row_lower):
                return newton
        except np.linalg.LinAlgError:
            eigenvalues, vectors = np.linalg.eigh(hessian)
            eigenvalues = np.maximum(np.abs(eigenvalues), 1e-3 * max(1.0, float(np.max(np.abs(eigenvalues)))))
            convex = (vectors * eigenvalues) @ vectors.T
        arguments = self._call.arg_arrays
        arguments[0][:] = convex.ravel(order="F")
        arguments[1][:] = gradient
        arguments[2][:] = rows.ravel(order="F")
        arguments[3][:] = np.maximum(row_lower, -1e20)
        arguments[4][:] = 1e20
        arguments[5][:] = lower
        arguments[6][:] = upper
        for unused in (7, 8, 9):
            arguments[unused][:] = 0.0
        try:
            self._call.call()
        except RuntimeError:  # DAQP gave up (contradictory rows): no step
            return None
        step = self._call.result_arrays[0].copy()
        return step if np.all(np.isfinite(step)) and _keeps(step, lower, upper, rows, row_lower) else None


def _keeps(step: np.ndarray, lower: np.ndarray, upper: np.ndarray, rows: np.ndarray, row_lower: np.ndarray) -> bool:
    """Whether a step keeps the bounds and the rows (to _FEASIBILITY_M)."""
    return bool(
        np.all(step >= lower - _FEASIBILITY_M)
        and np.all(step <= upper + _FEASIBILITY_M)
        and np.all(rows @ step >= row_lower - _FEASIBILITY_M)
    )
