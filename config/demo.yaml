# The scene `make demo` records: a shallow bed of 1,000-odd grains in the open box, a few rigid
# boxes and cylinders dropped onto it, and the control ball, which ball_driver sweeps along a
# figure eight with its centre above the grains (so the movie shows the ball, the furrow it ploughs
# and the bodies it shoves). The bed leaves a gap where the ball starts, so no grain starts inside it.
world:
  gravity: [0.0, 0.0, -9.81]
  dt: 5.0e-4
  solver: dem
  neighbours: verlet_list
  precision: float32
  device: auto
  seed: 0
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3, density: 1000.0}
particles:
  - block: {lower: [-0.26, -0.26, 0.02], upper: [-0.08, 0.26, 0.29], radius: 0.015, spacing: 0.031, jitter: 0.2}
  - block: {lower: [0.08, -0.26, 0.02], upper: [0.26, 0.26, 0.29], radius: 0.015, spacing: 0.031, jitter: 0.2}
  - block: {lower: [-0.05, -0.26, 0.02], upper: [0.05, -0.08, 0.29], radius: 0.015, spacing: 0.031, jitter: 0.2}
  - block: {lower: [-0.05, 0.08, 0.02], upper: [0.05, 0.26, 0.29], radius: 0.015, spacing: 0.031, jitter: 0.2}
bodies:
  - box: {size: [0.12, 0.06, 0.045], sphere_radius: 0.015}     # 4 x 2 x 2 spheres
    density: 600.0
    count: 4
    orientation: random
    grid: {lower: [-0.16, -0.12, 0.36], upper: [0.16, 0.12, 0.36]}
  - cylinder: {radius: 0.04, length: 0.06, sphere_radius: 0.015}
    density: 600.0
    count: 2
    orientation: random
    grid: {lower: [-0.1, 0.0, 0.45], upper: [0.1, 0.0, 0.45]}
planes:
  - {normal: [0, 0, 1], offset: 0.0}      # floor
  - {normal: [1, 0, 0], offset: 0.3}      # wall x = -0.3
  - {normal: [-1, 0, 0], offset: 0.3}     # wall x = +0.3
  - {normal: [0, 1, 0], offset: 0.3}      # wall y = -0.3
  - {normal: [0, -1, 0], offset: 0.3}     # wall y = +0.3
control_sphere: {position: [0.0, 0.0, 0.1], radius: 0.06}
collisions: {particles: true}
