# pile_100k.yaml watched by sensors: a 640x480 depth camera at 30 Hz looking down at the bed from
# one corner, and a height map of the whole floor at 10 Hz (5 mm cells). Topics:
# sensors/corner/depth, camera_info, pose, points; sensors/bed/height, info (docs/ros_interface.md).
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
sensors:
  - name: corner
    depth_camera: {width: 640, height: 480, horizontal_fov: 1.2, near: 0.1, far: 6.0}
    position: [-1.2, -1.2, 1.6]
    orientation: [-0.1150751, 0.2778159, 0.3649717, 0.8811196]   # yaw 45 deg, then 35 deg down
    rate_hz: 30
  - name: bed
    height_map: {lower: [-0.6, -0.6], upper: [0.6, 0.6], resolution: 0.005}
    rate_hz: 10
