"""Classical controllers: observation in, action out (SB3-style ``predict``)."""

from .baseline import KanayamaPointToPose, PolarPointToPose, ThesisPointToPose, ThesisWallFollow
from .time_optimal import TimeOptimalPointToPose

__all__ = [
    "KanayamaPointToPose",
    "PolarPointToPose",
    "ThesisPointToPose",
    "ThesisWallFollow",
    "TimeOptimalPointToPose",
]
