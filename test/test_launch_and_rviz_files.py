"""launch_ros and RViz are not installable here: parse what ships and check it names what the node has."""
import ast
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def test_launch_file_compiles_and_declares_the_node_parameters():
    src = (REPO / "launch" / "sim.launch.py").read_text()
    tree = ast.parse(src)
    compile(tree, "sim.launch.py", "exec")
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    args = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "ARGS")
    declared = {k.value for k in args.value.keys}
    node_params = set((REPO / "impetus_ros" / "ros" / "sim_node.py").read_text()
                      .split("declare_parameter(\"")[1:])
    node_params = {p.split('"')[0] for p in node_params}
    assert {"scene", "device", "rate_hz", "publish_rate_hz", "frame_id"} <= declared
    assert declared - {"rviz", "use_sim_time"} <= node_params  # no argument the node lacks


def test_rviz_config_shows_the_node_topics_in_world():
    cfg = yaml.safe_load((REPO / "config" / "impetus.rviz").read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "world"
    topics = {d["Class"]: d["Topic"]["Value"] for d in vm["Displays"] if "Topic" in d}
    assert topics["rviz_default_plugins/MarkerArray"] == "/particles/markers"
    assert topics["rviz_default_plugins/PoseArray"] == "/particles/poses"
