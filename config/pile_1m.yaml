# 1M spheres (100^3 lattice) dropped into a box with the control ball: a scene for a GPU.
world: {dt: 2.5e-4, solver: dem, neighbours: verlet_list}
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3, density: 1000.0}
particles:
  - block: {lower: [-1.07, -1.07, 0.0], upper: [1.07, 1.07, 2.14], radius: 0.01, spacing: 0.0212, jitter: 0.1}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
  - {normal: [1, 0, 0], offset: 1.2}
  - {normal: [-1, 0, 0], offset: 1.2}
  - {normal: [0, 1, 0], offset: 1.2}
  - {normal: [0, -1, 0], offset: 1.2}
control_sphere: {position: [0.0, 0.0, 2.4], radius: 0.1}
