"""A rigid body that starts (or is teleported) overlapping something is released like a grain:
its centre of mass and its spheres leave at no more than world.max_separation_speed, it ends
outside, and the load says which body overlaps what. A body that lands by itself keeps its
restitution; speed figures include bodies."""
import logging
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
CUBE_MESH = str(REPO / "test" / "data" / "cube_mesh.stl")  # a 10 cm cube about its centre
BOX = {"size": [0.10, 0.06, 0.04], "sphere_radius": 0.01}  # 5 x 3 x 2 spheres
CAP = 10.0  # the default world.max_separation_speed
TOLERANCE = 1.02  # gravity's few steps and round-off on top of the cap
WALL = {"box": {"size": [0.3, 0.3, 0.3]}}  # the body sits well inside it


def scene(gravity=(0.0, 0.0, 0.0), **parts) -> dict:
    return {"world": {"dt": 1e-3, "gravity": list(gravity)},
            "material": {"stiffness": 2e3, "restitution": 0.3, "friction": 0.0},
            "particles": parts.pop("particles", []), **parts}


def body(position, **extra) -> dict:
    return {"box": BOX, "position": list(position), "density": 500, **extra}


def collider(shape: dict, mode: str = "static") -> dict:
    return {"name": "wall", "shape": shape, "position": [0, 0, 0], "mode": mode}


def sphere_speeds(w) -> np.ndarray:
    """Each body sphere's speed, from its body's rigid motion."""
    b, s = w.body_state(), w.body_spheres()
    k = s["body"]
    arm = s["position"].astype(np.float64) - b["position"][k]
    v = b["velocity"][k] + np.cross(b["angular_velocity"][k], arm)
    return np.linalg.norm(v, axis=1)


def fastest_while_stepping(w, steps: int) -> tuple[float, float]:
    """(fastest centre of mass, fastest body sphere) over ``steps`` single steps."""
    com = sph = 0.0
    for _ in range(steps):
        w.step(1)
        com = max(com, float(np.linalg.norm(w.body_state()["velocity"], axis=1).max()))
        sph = max(sph, float(sphere_speeds(w).max()))
    return com, sph


def box_depth(p: np.ndarray, half: float) -> np.ndarray:
    """How deep each point lies inside a cube of half edge ``half`` at the origin (<0: outside)."""
    q = np.abs(p) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return np.where(outside > 0, -outside, -q.max(axis=1))


def assert_released_at_the_cap(w, steps: int = 120):
    com, sph = fastest_while_stepping(w, steps)
    assert com <= CAP * TOLERANCE, f"centre of mass left at {com:.3g} m/s"
    assert sph <= CAP * TOLERANCE, f"a sphere left at {sph:.3g} m/s"
    assert com > 0.2 * CAP  # it was pushed out, not held


def test_a_box_centred_on_the_floor_leaves_at_the_cap_and_ends_above_it(make_world):
    w = make_world(scene(gravity=(0, 0, -9.81), planes=[{"normal": [0, 0, 1]}], bodies=[body([0, 0, 0])]))
    assert_released_at_the_cap(w, 60)
    s = w.body_spheres()
    assert (s["position"][:, 2] - s["radius"]).min() > 0.0  # above the floor


@pytest.mark.parametrize("mode", ["static", "kinematic"])
def test_a_body_inside_a_box_collider_leaves_at_the_cap_and_ends_outside(make_world, mode):
    w = make_world(scene(colliders=[collider(WALL, mode)], bodies=[body([0.02, 0, 0])]))
    assert_released_at_the_cap(w)
    s = w.body_spheres()
    assert (box_depth(s["position"].astype(np.float64), 0.15) + s["radius"]).max() < 1e-3


def test_a_body_inside_a_sphere_collider_leaves_at_the_cap_and_ends_outside(make_world):
    w = make_world(scene(colliders=[collider({"sphere": {"radius": 0.15}})], bodies=[body([0.02, 0, 0])]))
    assert_released_at_the_cap(w)
    s = w.body_spheres()
    assert (np.linalg.norm(s["position"], axis=1) - s["radius"]).min() > 0.15 - 1e-3


def test_a_body_inside_a_closed_mesh_leaves_at_the_cap_and_ends_outside(make_world):
    mesh = {"mesh": {"file": CUBE_MESH, "scale": 3.0}}  # a 30 cm cube
    w = make_world(scene(colliders=[collider(mesh)], bodies=[body([0.02, 0, 0])]))
    assert_released_at_the_cap(w)
    s = w.body_spheres()
    assert (box_depth(s["position"].astype(np.float64), 0.15) + s["radius"]).max() < 1e-3


def test_a_body_started_among_grains_leaves_at_the_cap_and_ends_clear_of_them(make_world, caplog):
    # a layer of heavy grains under the body, its lower spheres a radius into them
    grains = {"block": {"lower": [-0.05, -0.03, -0.03], "upper": [0.05, 0.03, -0.009],
                        "radius": 0.01, "spacing": 0.02}}
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        w = make_world(scene(particles=[grains], material={"stiffness": 2e3, "restitution": 0.3,
                                                           "friction": 0.0, "density": 20000.0},
                             bodies=[body([0.0, 0.0, 0.0], density=50)]))
    [line] = [r.getMessage() for r in caplog.records if "starts overlapping" in r.getMessage()]
    assert line.startswith("body 0 (box) starts overlapping particle ") and " by 0.01 m: " in line
    assert_released_at_the_cap(w)
    s, g = w.body_spheres(), w.state()
    gap = np.linalg.norm(s["position"][:, None, :] - g["position"][None, :, :], axis=2)
    assert (gap - s["radius"][:, None] - g["radius"][None, :]).min() > -1e-3


def test_a_body_teleported_into_the_floor_leaves_at_the_cap(make_world):
    w = make_world(scene(planes=[{"normal": [0, 0, 1]}], bodies=[body([0, 0, 0.5])]))
    w.step(5)
    w.set_body_pose(0, [0, 0, 0.0])
    assert_released_at_the_cap(w, 60)


def test_a_body_landing_on_the_floor_by_itself_still_bounces_with_its_restitution(make_world):
    """An impact faster than the cap is no release: it comes back at e times its speed."""
    e, v = 0.9, 20.0
    w = make_world(scene(planes=[{"normal": [0, 0, 1]}], bodies=[body([0, 0, 0.05], velocity=[0, 0, -v])],
                         material={"stiffness": 1e5, "restitution": e, "friction": 0.0}, world={"dt": 1e-5}))
    w.step(1000)
    vz = float(w.body_state()["velocity"][0][2])
    assert vz == pytest.approx(e * v, rel=0.05)


def test_the_load_says_which_body_starts_overlapping_what(make_world, caplog):
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        make_world(scene(planes=[{"normal": [0, 0, 1]}], bodies=[body([0, 0, 0.5]), body([0, 0, 0])]))
    lines = [r.getMessage() for r in caplog.records if "starts overlapping" in r.getMessage()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("body 1 (box) starts overlapping plane 0 by 0.02 m: ")
    assert "no more than max_separation_speed (10 m/s)" in lines[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        make_world(scene(colliders=[collider(WALL, "kinematic")], bodies=[body([0.02, 0, 0])]))
    [line] = [r.getMessage() for r in caplog.records if "starts overlapping" in r.getMessage()]
    assert line.startswith("body 0 (box) starts overlapping collider 'wall' by 0.15 m: ")


def test_bodies_clear_of_everything_start_without_a_warning(make_world, caplog):
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        make_world(scene(planes=[{"normal": [0, 0, 1]}], bodies=[body([0, 0, 0.5])]))
    assert not [r for r in caplog.records if "overlapping" in r.getMessage()]


def test_every_speed_figure_includes_the_bodies(make_world):
    """A body flying at 6 m/s and spinning at 50 rad/s among grains at rest: max_speed is its
    fastest sphere's (a corner's), max_body_speed its centre of mass's."""
    grain = {"position": [1.0, 0, 0], "radius": 0.01}
    w = make_world(scene(particles=[grain], bodies=[body([0, 0, 0], velocity=[6, 0, 0],
                                                         angular_velocity=[0, 0, 50])]))
    w.step(1)
    st = w.stats()
    assert st["max_body_speed"] == pytest.approx(6.0, rel=1e-4)
    assert st["max_speed"] == pytest.approx(float(sphere_speeds(w).max()), rel=1e-4)
    assert st["max_speed"] > 7.0  # a corner sphere: |(6 + 50 * 0.02, 50 * 0.04)|
    empty = make_world(scene(particles=[grain])).stats()
    assert (empty["max_speed"], empty["max_body_speed"]) == (0.0, 0.0)


def test_body_setters_in_a_scene_without_bodies_say_so(make_world):
    w = make_world(scene(particles=[{"position": [0, 0, 0], "radius": 0.01}]))
    for call in (lambda: w.set_body_pose(0, [0, 0, 0]), lambda: w.set_body_velocity(0, [0, 0, 0])):
        with pytest.raises(IndexError, match=r"^this scene has no rigid bodies \(body index 0\)$"):
            call()
    one = make_world(scene(bodies=[body([0, 0, 0])]))
    with pytest.raises(IndexError, match=r"^body index must be 0 \.\. 0, got 1$"):
        one.set_body_pose(1, [0, 0, 0])
