# Small scene with rigid bodies for node tests: 49 spheres on the floor, a box, a cylinder and a
# two-sphere cluster resting among them, a control ball above.
world: {dt: 5.0e-4, device: cpu}
material: {restitution: 0.3, friction: 0.4, stiffness: 2.0e3}
particles:
  - block: {lower: [-0.12, -0.12, 0.0], upper: [0.12, 0.12, 0.03], radius: 0.015, spacing: 0.031}
bodies:
  - box: {size: [0.09, 0.06, 0.03], sphere_radius: 0.015}
    position: [0.0, 0.2, 0.016]
  - cylinder: {radius: 0.03, length: 0.03, sphere_radius: 0.015}
    position: [0.2, 0.0, 0.016]
  - spheres: {centers: [[0, 0, 0], [0.02, 0, 0]], radii: [0.015, 0.015]}
    position: [-0.2, 0.0, 0.016]
planes:
  - {normal: [0, 0, 1], offset: 0.0}
control_sphere: {position: [0.0, 0.0, 0.5], radius: 0.05}
