"""The particle world. Imports no ROS: usable headless, from tests, and from the node."""
from .scene import Scene, SceneError, load_scene
from .world import NonFiniteStateError, World

__all__ = ["World", "Scene", "SceneError", "NonFiniteStateError", "load_scene"]
