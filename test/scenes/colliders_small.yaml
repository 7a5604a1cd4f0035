# Small scene with colliders for node tests: one layer of 36 spheres resting on a static plate
# (no floor), a kinematic paddle and the scoop mesh above them, and the control ball.
world: {dt: 5.0e-4, device: cpu}
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3}
particles:
  - block: {lower: [-0.09, -0.09, 0.0], upper: [0.09, 0.09, 0.03], radius: 0.015, spacing: 0.031}
colliders:
  - name: plate
    shape: {box: {size: [0.4, 0.4, 0.02]}}
    position: [0.0, 0.0, -0.01]
    mode: static
  - name: paddle
    shape: {box: {size: [0.2, 0.02, 0.05]}}
    position: [0.0, 0.0, 0.4]
    mode: kinematic
  - name: scoop
    shape: {mesh: {file: ../../config/meshes/scoop.stl}}
    position: [0.5, 0.0, 0.4]
    mode: kinematic
control_sphere: {position: [0.0, 0.0, 0.8], radius: 0.05}
