# Dense settling pile: 10,648 spheres (22^3 lattice, nearly touching) dropped into a box.
world: {dt: 2.0e-4, solver: dem, neighbours: verlet_list}
material: {restitution: 0.3, friction: 0.5, stiffness: 2.0e3, density: 1000.0}
particles:
  - block: {lower: [-0.226, -0.226, 0.0], upper: [0.226, 0.226, 0.452], radius: 0.01, spacing: 0.0205, jitter: 0.05}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
  - {normal: [1, 0, 0], offset: 0.25}
  - {normal: [-1, 0, 0], offset: 0.25}
  - {normal: [0, 1, 0], offset: 0.25}
  - {normal: [0, -1, 0], offset: 0.25}
