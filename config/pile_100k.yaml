# 100k spheres (47^3 lattice) dropped into a box with the control ball: the GPU-scale scene.
world: {dt: 2.5e-4, solver: dem, neighbours: verlet_list}
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3, density: 1000.0}
particles:
  - block: {lower: [-0.5, -0.5, 0.0], upper: [0.5, 0.5, 0.98], radius: 0.01, spacing: 0.0212, jitter: 0.1}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
  - {normal: [1, 0, 0], offset: 0.6}
  - {normal: [-1, 0, 0], offset: 0.6}
  - {normal: [0, 1, 0], offset: 0.6}
  - {normal: [0, -1, 0], offset: 0.6}
control_sphere: {position: [0.0, 0.0, 1.2], radius: 0.1}
