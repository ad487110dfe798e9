"""Calling a casadi.Function from a Python loop without conversion overhead.

``casadi.Function.__call__`` converts numpy arrays to DM and back (about 15 us a call);
``Function.buffer()`` evaluates on memory we own (about 0.2 us of overhead), which is what a
1 kHz closed loop in Python needs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """A casadi.Function bound to preallocated numpy arrays.

    Fill ``inputs[i]`` in place (``arr[...] = value``), call the object, read ``outputs[i]``.
    Matrices are Fortran-ordered arrays of the Function's (dense) shapes, as CasADi stores
    them.

    Parameters
    ----------
    function : casadi.Function
        A function with dense inputs and outputs.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self.inputs = [np.zeros(function.size_in(i), order="F") for i in range(function.n_in())]
        self.outputs = [np.zeros(function.size_out(i), order="F") for i in range(function.n_out())]
        self._buffer, self._eval = function.buffer()
        for i, arr in enumerate(self.inputs):
            self._buffer.set_arg(i, memoryview(arr.reshape(-1, order="F")))
        for i, arr in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(arr.reshape(-1, order="F")))

    def __call__(self) -> None:
        """Evaluate on the current inputs into the outputs."""
        self._eval()
