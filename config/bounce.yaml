# One sphere dropped from 1 m onto the floor: rebound height follows restitution^2 per bounce.
world: {dt: 1.0e-4, solver: dem}
material: {restitution: 0.8, friction: 0.0, stiffness: 1.0e5}
particles:
  - {position: [0.0, 0.0, 1.0], radius: 0.05, mass: 0.1}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
collisions: {particles: false}
