# A scoop through a bin of grains: ~3,200 spheres of 6 mm radius in a 36 x 24 cm bin whose four
# walls are static box colliders (the floor is a plane), and an open-topped box scoop
# (meshes/scoop.stl, 12 x 10 x 5 cm, 5 mm walls) as a kinematic collider. Drive the scoop on
# `colliders/scoop/pose`, e.g. a loop in the x-z plane that dips through the bed and lifts out:
#   ball_driver --collider scoop --path loop --size 0.08 --height 0.1 --speed 0.15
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
  - block: {lower: [-0.17, -0.11, 0.007], upper: [0.17, 0.11, 0.1], radius: 0.006, spacing: 0.0125, jitter: 0.2}
planes:
  - {normal: [0, 0, 1], offset: 0.0}      # floor
colliders:
  - name: wall_x_min
    shape: {box: {size: [0.02, 0.28, 0.15]}}
    position: [-0.19, 0.0, 0.075]
    mode: static
  - name: wall_x_max
    shape: {box: {size: [0.02, 0.28, 0.15]}}
    position: [0.19, 0.0, 0.075]
    mode: static
  - name: wall_y_min
    shape: {box: {size: [0.36, 0.02, 0.15]}}
    position: [0.0, -0.13, 0.075]
    mode: static
  - name: wall_y_max
    shape: {box: {size: [0.36, 0.02, 0.15]}}
    position: [0.0, 0.13, 0.075]
    mode: static
  - name: scoop
    shape: {mesh: {file: meshes/scoop.stl, scale: 1.0}}   # origin: the middle of its outer bottom
    position: [0.08, 0.0, 0.1]            # where the loop above starts, above the bed
    orientation: [0.0, 0.0, 0.0, 1.0]
    mode: kinematic
    material: {friction: 0.5}
collisions: {particles: true}
