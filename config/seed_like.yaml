# The seed project's setup: 10,240 spheres, impulse solver, fixed 64^3 grid with 4 slots per cell.
# The slots grid drops particles from full cells; world.stats()["dropped_particles"] counts them.
world:
  gravity: [0.0, 0.0, -9.81]
  dt: 1.0e-3
  solver: impulse
  neighbours: slots
  slots_grid: {dims: 64, slots_per_cell: 4, lower: [-1.6, -1.6, -0.1], cell_size: 0.05}
  precision: float32
  device: auto
material: {restitution: 0.5, friction: 0.3, density: 1000.0}
particles:
  - block: {lower: [-0.96, -0.96, 0.1], upper: [0.96, 0.96, 0.7], radius: 0.025, spacing: 0.06, jitter: 0.2}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
  - {normal: [1, 0, 0], offset: 1.0}
  - {normal: [-1, 0, 0], offset: 1.0}
  - {normal: [0, 1, 0], offset: 1.0}
  - {normal: [0, -1, 0], offset: 1.0}
control_sphere: {position: [0.0, 0.0, 1.0], radius: 0.2}
