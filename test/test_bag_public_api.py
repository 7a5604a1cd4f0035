"""impetus_ros.bag uses only the public API of rosbags and mcap, so their updates cannot break it.

rosbags documents its API per package (rosbags.rosbag2, rosbags.typesys, ...: the names in their
__all__); its modules (rosbags.rosbag2.metadata, storage_mcap) are internals. mcap documents its
modules (mcap.writer, mcap.records, ...) and keeps internals in _underscored ones.
"""
import ast
import importlib
from pathlib import Path

import pytest

BAG = Path(__file__).resolve().parents[1] / "impetus_ros" / "bag"


def imports():
    for src in sorted(BAG.glob("*.py")):
        for node in ast.walk(ast.parse(src.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                yield src.name, node.module, [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                for a in node.names:
                    yield src.name, a.name, []


@pytest.mark.parametrize("src,module,names", [i for i in imports()
                                              if i[1].split(".")[0] in ("rosbags", "mcap")])
def test_only_public_names_of_rosbags_and_mcap(src, module, names):
    mod = importlib.import_module(module)
    assert not any(part.startswith("_") for part in module.split(".")), (src, module)
    if module.startswith("rosbags"):
        assert hasattr(mod, "__path__"), f"{src}: {module} is an internal module of rosbags"
    public = getattr(mod, "__all__", None)
    for name in names:
        assert not name.startswith("_"), (src, module, name)
        assert public is None or name in public, f"{src}: {module}.{name} is not exported"
