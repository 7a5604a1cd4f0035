# Rigid bodies in the granular bed: the default scene's 2,560 grains poured into the open box,
# with 16 boxes and 12 cylinders (each a rigid set of spheres) dropped in above them. The control
# ball can push them around (drive it on `control_sphere/pose`, see `ball_driver`); their poses
# are on `bodies/poses`.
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
  - block: {lower: [-0.26, -0.26, 0.04], upper: [0.26, 0.26, 0.36], radius: 0.015, spacing: 0.031, jitter: 0.2}
bodies:
  - box: {size: [0.12, 0.06, 0.045], sphere_radius: 0.015}     # 4 x 2 x 2 spheres
    density: 600.0
    count: 16
    orientation: random
    grid: {lower: [-0.2, -0.2, 0.45], upper: [0.2, 0.2, 0.6]}
  - cylinder: {radius: 0.04, length: 0.06, sphere_radius: 0.015}
    density: 600.0
    count: 12
    orientation: random
    random: {lower: [-0.2, -0.2, 0.65], upper: [0.2, 0.2, 0.8]}
planes:
  - {normal: [0, 0, 1], offset: 0.0}      # floor
  - {normal: [1, 0, 0], offset: 0.3}      # wall x = -0.3
  - {normal: [-1, 0, 0], offset: 0.3}     # wall x = +0.3
  - {normal: [0, 1, 0], offset: 0.3}      # wall y = -0.3
  - {normal: [0, -1, 0], offset: 0.3}     # wall y = +0.3
control_sphere: {position: [0.0, 0.0, 0.9], radius: 0.06}
collisions: {particles: true}
