"""NumPy's names for the few functions the per-robot dynamics calls, compiled for plain floats
(numba). The generated kernel module (:func:`wmr_gym._kernels.kernel_source`) binds ``xp`` to
this module where the Python code has NumPy (N robots) or :class:`wmr_gym.scalar.ScalarMath`
(one robot). Imported only when numba is installed."""

from __future__ import annotations

import math

import numba

from .scalar import ScalarMath

_jit = numba.njit(cache=True)


@_jit
def abs(x):  # NumPy's name
    return math.fabs(x)


@_jit
def copysign(a, b):
    return math.copysign(a, b)


@_jit
def cos(x):
    return math.cos(x)


@_jit
def sin(x):
    return math.sin(x)


@_jit
def tanh(x):
    return math.tanh(x)


@_jit
def sqrt(x):
    return math.sqrt(x)


@_jit
def hypot(a, b):
    return math.hypot(a, b)


@_jit
def arctan2(a, b):
    return math.atan2(a, b)


# the branchy ones: ScalarMath's own code, compiled (one source for both)
where = _jit(ScalarMath.where)
clip = _jit(ScalarMath.clip)
maximum = _jit(ScalarMath.maximum)
minimum = _jit(ScalarMath.minimum)
