# Checkpoint tests: a cohesive, rolling-resistant 2-D packing falling onto a removable gate, pushed
# by a moving piston wall.
dimension: 2
domain: {lo: [0, 0], hi: [0.04, 0.04]}
time: {steps: 400, dt: auto}
gravity: [0, -9.81]
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5, rolling_friction: 0.2, cohesion_energy: 0.05}
  - {materials: [sand, steel], restitution: 0.3, friction: 0.4, rolling_friction: 0.1}
walls:
  - {type: box, name: container, lo: [0, 0], hi: [0.04, 0.04], inside: true, material: steel}
  - {type: plane, name: piston, point: [0.0045, 0], normal: [1, 0], velocity: [0.3, 0], material: steel}
  - {type: plane, name: gate, point: [0, 0.0117], normal: [0, 1], remove_at: 0.0004, material: steel}
particles:
  - type: lattice
    material: sand
    radius: 0.0005
    region: {lo: [0.0045, 0.012], hi: [0.035, 0.025]}
    spacing: 0.001
    jitter: 0.00002
    velocity: [0.05, -0.5]
    seed: 3
output: {thermo_every: 100, final_state: false}
