"""launch_ros and RViz are not installable here: parse what ships and check it names what the node has."""
import ast
from pathlib import Path

import yaml

from impetus_ros.ros import parameters

REPO = Path(__file__).resolve().parents[1]


def _launch_tree():
    src = (REPO / "launch" / "sim.launch.py").read_text()
    tree = ast.parse(src)
    compile(tree, "sim.launch.py", "exec")
    return tree


def _dict_keys(tree, name):
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == name)
    return {k.value for k in node.value.keys}


def _node_calls(tree):
    """executable name: the Node(...) call that starts it."""
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node"]
    return {next(k.value.value for k in c.keywords if k.arg == "executable"): c for c in calls}


def test_launch_file_compiles_and_declares_the_node_parameters():
    tree = _launch_tree()
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    declared = _dict_keys(tree, "NODE_ARGS")
    assert {"scene", "device", "rate_hz", "publish_rate_hz", "frame_id"} <= declared
    assert declared <= set(parameters.NAMES)  # no argument the node lacks


def test_launch_file_never_puts_sim_node_on_sim_time():
    """sim_node publishes /clock: on use_sim_time it would wait for its own clock and freeze."""
    tree = _launch_tree()
    assert "use_sim_time" not in _dict_keys(tree, "NODE_ARGS")
    sim = ast.dump(_node_calls(tree)["sim_node"])
    assert "NODE_ARGS" in sim and "use_sim_time" not in sim  # its parameters: NODE_ARGS only
    assert "use_sim_time" in ast.dump(_node_calls(tree)["rviz2"])  # the viewer may follow /clock


def test_rviz_config_shows_the_node_topics_in_world():
    cfg = yaml.safe_load((REPO / "config" / "impetus.rviz").read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "world"
    topics = {d["Class"]: d["Topic"]["Value"] for d in vm["Displays"] if "Topic" in d}
    assert topics["rviz_default_plugins/MarkerArray"] == "/particles/markers"
    assert topics["rviz_default_plugins/PoseArray"] == "/particles/poses"
