"""Shared pieces of the sim_node tests: the small scene, a subscription collector, a service call.
The fixtures that start the node in-process are in conftest.py."""
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENE = str(Path(__file__).parent / "scenes" / "small_box.yaml")


def collect(peer, msg_type, topic):
    got = []
    peer.create_subscription(msg_type, topic, got.append, 10)
    return got


def call(peer, spin_until, srv_type, name, request):
    client = peer.create_client(srv_type, name)
    assert spin_until(client.service_is_ready), f"{name} not available"
    fut = client.call_async(request)
    assert spin_until(fut.done)
    return fut.result()
