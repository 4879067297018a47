"""Classical controllers: observation in, action out (SB3-style ``predict``)."""

from .baseline import KanayamaPointToPose, PolarPointToPose, ThesisPointToPose, ThesisWallFollow

__all__ = ["KanayamaPointToPose", "PolarPointToPose", "ThesisPointToPose", "ThesisWallFollow"]
