"""The particle world. Imports no ROS: usable headless, from tests, and from the node.

The World (and with it Warp) is imported on first use, so reading or refusing a scene file costs
no Warp start-up (impetus-sim loads the scene before it needs the World).
"""
from .scene import Scene, SceneError, load_scene

__all__ = ["World", "Scene", "SceneError", "SimulationFault", "NonFiniteStateError", "RunawayStateError",
           "load_scene"]
_FROM_WORLD = {"World", "SimulationFault", "NonFiniteStateError", "RunawayStateError"}


def __getattr__(name):
    if name in _FROM_WORLD:
        from . import world
        return getattr(world, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
