"""Controllers a user might write, for the benchmark harness tests (``module:Class`` specs)."""

import numpy as np


class GentleForward:
    """Drives gently forward: a valid (if useless) controller."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.array([0.05, 0.05], dtype=np.float32), state


class ReturnsNaN:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.array([np.nan, 0.0], dtype=np.float32), state
