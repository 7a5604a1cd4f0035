# Default scene: 2,560 spheres poured into an open box (floor + 4 walls) with a control ball
# hovering above them. Drive the ball on `control_sphere/pose` (see `ball_driver`).
world:
  gravity: [0.0, 0.0, -9.81]
  dt: 5.0e-4            # physics step, seconds (a contact lasts ~12 steps at this stiffness)
  solver: dem
  neighbours: verlet_list
  precision: float32
  device: auto          # CUDA if present, else CPU
  seed: 0
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3, density: 1000.0}
particles:
  - block: {lower: [-0.26, -0.26, 0.04], upper: [0.26, 0.26, 0.36], radius: 0.015, spacing: 0.031, jitter: 0.2}
planes:
  - {normal: [0, 0, 1], offset: 0.0}      # floor
  - {normal: [1, 0, 0], offset: 0.3}      # wall x = -0.3
  - {normal: [-1, 0, 0], offset: 0.3}     # wall x = +0.3
  - {normal: [0, 1, 0], offset: 0.3}      # wall y = -0.3
  - {normal: [0, -1, 0], offset: 0.3}     # wall y = +0.3
control_sphere: {position: [0.0, 0.0, 0.5], radius: 0.06}
collisions: {particles: true}
