"""The particle world. Imports no ROS: usable headless, from tests, and from the node."""
from .scene import Scene, SceneError, load_scene
from .world import NonFiniteStateError, RunawayStateError, SimulationFault, World

__all__ = ["World", "Scene", "SceneError", "SimulationFault", "NonFiniteStateError", "RunawayStateError",
           "load_scene"]
