"""Classical controllers: observation in, action out (SB3-style ``predict``)."""

from .baseline import KanayamaPointToPose, ThesisPointToPose, ThesisWallFollow

__all__ = ["KanayamaPointToPose", "ThesisPointToPose", "ThesisWallFollow"]
