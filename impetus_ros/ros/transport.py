"""The Fast DDS publication mode sim_node runs with, chosen before rclpy starts Fast DDS.

rmw_fastrtps (Jazzy) publishes synchronously by default: the publishing thread itself copies a
message into the writer's history and then through the transport to every reader. For a 16 MB
cloud or 56 MB of poses that second half is most of the hand-off (measured in
``python -m impetus_ros.bench.delivery``). Asynchronously, the write returns once the message is
in the history (our buffer may then be reused: the history holds its own copy) and Fast DDS's own
thread delivers it. Only this process's writers are affected; subscribers need nothing.
A mode the user set (RMW_FASTRTPS_PUBLICATION_MODE) is kept.
"""
from __future__ import annotations

import os

PUBLICATION_MODE = "RMW_FASTRTPS_PUBLICATION_MODE"
PREFERRED = "ASYNCHRONOUS"


def prefer_asynchronous_publishing(environ=os.environ) -> str:
    """Sets the mode unless one is set (call before rclpy.init); returns the mode in effect."""
    if not environ.get(PUBLICATION_MODE):
        environ[PUBLICATION_MODE] = PREFERRED
    return environ[PUBLICATION_MODE]


MODES = ("ASYNCHRONOUS", "SYNCHRONOUS", "AUTO")  # what rmw_fastrtps accepts


def publication_mode(environ=os.environ) -> str:
    """The mode this process's Fast DDS participant was made with (rmw warns about a value it does
    not know and falls back to its default, SYNCHRONOUS)."""
    mode = environ.get(PUBLICATION_MODE)
    if not mode:
        return "SYNCHRONOUS (rmw_fastrtps default)"
    if mode not in MODES:
        return f"SYNCHRONOUS (rmw_fastrtps default: {mode!r} is not one of {', '.join(MODES)})"
    return mode
