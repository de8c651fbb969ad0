# A 2-D pile: discs generated on a lattice fall into a box and settle.
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {end: 0.5, dt: auto}
gravity: [0, -9.81]
seed: 12345
materials:
  sand: {youngs_modulus: 1.0e8, poisson_ratio: 0.3, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
contact: {limit_force: repulsive, tension: clipped}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5, rolling_friction: 0.1}
  - {materials: [sand, steel], restitution: 0.5, friction: 0.3}
walls:
  - {type: box, name: container, lo: [0, 0], hi: [0.1, 0.1], inside: true, material: steel}
particles:
  - type: lattice
    material: sand
    radius: 0.001
    region: {lo: [0.02, 0.03], hi: [0.08, 0.09]}
    spacing: 0.0025
    jitter: 0.0002
    seed: 1
output: {thermo_every: 1000, snapshot_every: 5000, final_state: true}
