# A single sphere dropped onto a steel plane: bounce heights follow the restitution coefficient.
dimension: 3
domain: {lo: [-0.01, 0, -0.01], hi: [0.01, 0.05, 0.01]}
time: {end: 0.2, dt: auto, max_impact_speed: 1.0}
gravity: [0, -9.81, 0]
materials:
  glass: {youngs_modulus: 6.3e10, poisson_ratio: 0.24, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [glass, glass], restitution: 0.9, friction: 0.3}
  - {materials: [glass, steel], restitution: 0.8, friction: 0.3}
walls:
  - {type: plane, name: floor, point: [0, 0, 0], normal: [0, 1, 0], material: steel}
particles:
  - type: list
    material: glass
    radius: 0.002
    positions: [[0, 0.02, 0]]
    velocities: [[0, 0, 0]]
output: {thermo_every: 100, track: {ids: [0], every: 10}}
