"""bench/collider_placement.py: its two scenes are bed_rate's stirred bed with the colliders they
name, the parked ones far from every grain; a tiny run steps both placements of each scene to the
same bits on the CPU, and its table says what AUTO picks (inlined for the sphere alone, out of line
once shaped colliders are compiled in)."""
import json

import numpy as np

from impetus_ros.bench import collider_placement as cp
from impetus_ros.bench.peers import bed_rate as br


def test_the_scenes_add_parked_shapes_to_the_stirred_bed_and_touch_no_grain():
    b = br.bed(300, "stirred", settle=0.0)
    for scene, kinds in (("sphere", ("sphere",)), ("shaped", ("sphere", "box", "capsule", "cylinder", "mesh"))):
        w = cp.world(b, scene, "cpu", False)
        assert w.model.colliders.kinds == kinds
        top = float(w.positions()[:, 2].max())
        for c in cp.parked_colliders(scene):
            assert c["position"][2] - top > 1.0  # a metre over the bed's top
        w.step(20)
        for c in cp.parked_colliders(scene):
            assert np.allclose(w.collider_wrench(c["name"])[0], 0.0)


def test_a_tiny_run_steps_the_same_bits_both_ways_and_says_what_auto_picks(tmp_path):
    args = ["--sizes", "300", "--steps", "64", "--repeats", "1", "--device", "cpu", "--out", str(tmp_path)]
    assert cp.main(args) == 0
    d = json.loads((tmp_path / "collider_placement_cpu.json").read_text())
    rows = {(r["scene"], r["placement"]): r for r in d["rows"]}
    assert set(rows) == {(s, p) for s in cp.SCENES for p, _ in cp.PLACEMENTS}
    for scene in cp.SCENES:
        inl, out = rows[(scene, "inlined")], rows[(scene, "out of line")]
        assert inl["out_of_line"] is False and out["out_of_line"] is True
        assert inl["positions_sha"] == out["positions_sha"]
    assert {a["scene"]: a["out_of_line"] for a in d["autos"]} == {"sphere": False, "shaped": True}
    md = (tmp_path / "collider_placement_cpu.md").read_text()
    assert md.count("| yes |") == 2 and "| no |" not in md
