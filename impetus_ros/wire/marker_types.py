"""visualization_msgs/Marker type and action numbers: the one table the MarkerArray encoder, the
scene's marker builders and the bag's marker decoder all read."""
from __future__ import annotations

from enum import IntEnum


class MarkerType(IntEnum):
    CUBE = 1
    SPHERE = 2
    CYLINDER = 3
    SPHERE_LIST = 7
    TRIANGLE_LIST = 11


class MarkerAction(IntEnum):
    ADD = 0
    DELETEALL = 3


CUBE, SPHERE, CYLINDER = MarkerType.CUBE, MarkerType.SPHERE, MarkerType.CYLINDER
SPHERE_LIST, TRIANGLE_LIST = MarkerType.SPHERE_LIST, MarkerType.TRIANGLE_LIST
ADD, DELETEALL = MarkerAction.ADD, MarkerAction.DELETEALL
