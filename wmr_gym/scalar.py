"""Plain-number stand-ins for the few NumPy functions the per-robot code uses (one robot)."""

from __future__ import annotations

import math

__all__ = ["ScalarMath"]


class ScalarMath:
    """The few NumPy functions the tasks use, on plain numbers.

    A task's per-step code is written once with ``xp = sim.xp`` and ``r = sim.r``: for N robots
    ``xp`` is NumPy and ``r`` selects all rows, so ``pose[r, 0]`` is an array (N,); for the single
    env ``xp`` is this class and ``r = 0``, so the same lines run on plain numbers (NumPy's
    per-call cost would dominate one robot's step). The plant's sub-step kernel runs on it the
    same way for one robot. Tests check the two agree.
    """

    abs = staticmethod(abs)
    copysign = staticmethod(math.copysign)
    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    hypot = staticmethod(math.hypot)
    arctan2 = staticmethod(math.atan2)
    isnan = staticmethod(math.isnan)
    sqrt = staticmethod(math.sqrt)
    tanh = staticmethod(math.tanh)

    @staticmethod
    def sign(x):
        return float((x > 0) - (x < 0))

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def clip(x, lo, hi):
        return lo if x < lo else (hi if x > hi else x)

    @staticmethod
    def maximum(a, b):
        return a if a >= b else b

    @staticmethod
    def minimum(a, b):
        return a if a <= b else b

    @staticmethod
    def full(n, value):
        return value
