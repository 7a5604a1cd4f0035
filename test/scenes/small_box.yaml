# Small scene for node tests: 49 spheres resting on the floor, a control ball above them.
world: {dt: 5.0e-4, device: cpu}
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3}
particles:
  - block: {lower: [-0.12, -0.12, 0.0], upper: [0.12, 0.12, 0.03], radius: 0.015, spacing: 0.031}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
  - {normal: [1, 0, 0], offset: 0.3}
control_sphere: {position: [0.0, 0.0, 0.5], radius: 0.05}
