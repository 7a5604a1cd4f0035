"""package.xml declares every ROS package the code imports (rosdep installs from it; a package
missing there works here only because the environment happens to have it), and the tests' ROS
imports too (as test or exec dependencies)."""
import ast
import os
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# ROS packages by their names, for those this environment does not install (launch, launch_ros)
ROS_NAME = re.compile(r"^(rcl\w*|launch(_ros)?|ament_\w+|rosidl_\w+|\w+_(msgs|srvs|interfaces))$")
RUN = ("depend", "exec_depend")
TEST = RUN + ("test_depend",)


def imported(paths) -> dict[str, str]:
    """Top-level module imported -> the first file (relative to the repository) importing it."""
    out = {}
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                out.setdefault(name.split(".")[0], str(path.relative_to(REPO)))
    return out


def is_ros_package(name: str) -> bool:
    prefixes = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    installed = any((Path(p) / "share" / name / "package.xml").is_file() for p in prefixes if p)
    return installed or bool(ROS_NAME.match(name))


def declared(tags) -> set[str]:
    root = ET.parse(REPO / "package.xml").getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


def undeclared(paths, tags) -> dict[str, str]:
    have = declared(tags)
    return {m: where for m, where in imported(paths).items()
            if m not in sys.stdlib_module_names and is_ros_package(m) and m not in have}


def code_files():
    return [*(REPO / "impetus_ros").rglob("*.py"), *(REPO / "launch").glob("*.py")]


def test_every_ros_package_the_code_imports_is_an_exec_dependency():
    assert undeclared(code_files(), RUN) == {}


def test_every_ros_package_the_tests_import_is_a_dependency():
    assert undeclared((REPO / "test").rglob("*.py"), TEST) == {}


def test_the_walk_finds_the_message_packages():
    """The check above sees what it must: the code's own message imports."""
    found = {m for m in imported(code_files()) if is_ros_package(m)}
    assert {"rclpy", "geometry_msgs", "sensor_msgs", "builtin_interfaces", "launch_ros"} <= found
