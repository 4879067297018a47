"""Tasks: one module each, written once for one robot or N (see :mod:`wmr_gym.tasks.base`)."""

from .base import Episode, ObsField, ObsLayout, Overlay, StepResult, Task

__all__ = ["Task", "ObsField", "ObsLayout", "Episode", "StepResult", "Overlay"]
