# The README's default case: a small, fast 2-D sand-pile test. Green-sand discs (the paper's
# cohesion and rolling resistance, a reduced Young's modulus for speed) fill a hopper, the orifice
# lid is removed at t = 0.35 s, and the sand runs into the open box below and forms a pile.
# Geometry after the paper's sand-pile rig (Fig. 5): hopper 180 mm wide at the top, 40 mm orifice,
# 150 mm high, orifice 169 mm above the box rim; box 120 mm wide inside, 75 mm deep.
dimension: 2
domain: {lo: [-0.10, -0.01], hi: [0.10, 0.47]}
time: {end: 1.0, dt: auto, max_impact_speed: 2.5}
gravity: [0, -9.82]
seed: 2024
materials:
  sand: {youngs_modulus: 1.0e8, poisson_ratio: 0.3, density: 1720}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}
contact: {limit_force: repulsive, tension: clipped}
interactions:
  - {materials: [sand, sand], restitution: 0.01, friction: 0.5, rolling_friction: 0.3, cohesion_energy: 0.5}
  - {materials: [sand, steel], restitution: 0.01, friction: 0.35}
walls:
  - {type: polyline, name: box, points: [[-0.06, 0.075], [-0.06, 0.0], [0.06, 0.0], [0.06, 0.075]], material: steel}
  - {type: polyline, name: hopper_left, points: [[-0.02, 0.244], [-0.09, 0.394]], material: steel}
  - {type: polyline, name: hopper_right, points: [[0.02, 0.244], [0.09, 0.394]], material: steel}
  - {type: polyline, name: lid, points: [[-0.02, 0.244], [0.02, 0.244]], material: steel, remove_at: 0.35}
particles:
  - {type: random_fill, material: sand, radius: 0.0015, region: {lo: [-0.04, 0.29], hi: [0.04, 0.46]}, count: 900, seed: 7}
output: {thermo_every: 20000, final_state: true}
