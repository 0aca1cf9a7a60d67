"""A CasADi Function called through preallocated memory, without conversions: the simulator's step and
the bounded planner's derivatives are called thousands of times, where the DM conversions of an ordinary
call cost as much as the evaluation."""

from __future__ import annotations

import array

import casadi as ca
import numpy as np

__all__ = ["CasadiBuffers"]


class CasadiBuffers:
    """Preallocated arguments and results of one CasADi Function, called without conversions.

    The memory is `array.array`, whose items read back as Python floats (a
    numpy scalar read costs several times more on this hot path); `arg_arrays`
    and `result_arrays` are numpy views of the same memory for vector copies.
    """

    def __init__(self, function: ca.Function) -> None:
        self.args = [array.array("d", bytes(8 * function.nnz_in(i))) for i in range(function.n_in())]
        self.results = [array.array("d", bytes(8 * function.nnz_out(i))) for i in range(function.n_out())]
        self.arg_arrays = [np.frombuffer(a, dtype=float) for a in self.args]
        self.result_arrays = [np.frombuffer(a, dtype=float) for a in self.results]
        self._buffer, self.call = function.buffer()
        for i, memory in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(memory))  # type: ignore[call-arg]  # stub gap: SWIG takes size from the buffer
        for i, memory in enumerate(self.results):
            self._buffer.set_res(i, memoryview(memory))  # type: ignore[call-arg]  # (as set_arg)
