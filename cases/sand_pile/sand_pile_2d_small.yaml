# CI variant of sand_pile_2d.yaml: the same rig (walls, lid time, probes) with coarse discs
# (R = 2.5 mm, ~16x fewer particles), E = 1e8 Pa and 30 injection points; runs in well under a
# minute on one core. Its pile height is a regression reference (tests/cases), not the paper's
# 54 mm: with R = 2.5 mm the cohesion pull-off is ~3.5 disc weights instead of ~22 at R = 1 mm.
dimension: 2
domain: {lo: [-0.25, -0.01], hi: [0.25, 0.45]}
time: {end: 3.0, dt: auto, max_impact_speed: 2.5, collision_steps: 20}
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
  - {type: plane, name: table, point: [0, 0], normal: [0, 1], material: steel}
  - type: polyline
    name: box
    closed: true
    material: steel
    points: [[-0.067, 0.0], [-0.067, 0.082], [-0.060, 0.082], [-0.060, 0.007], [0.060, 0.007], [0.060, 0.082],
             [0.067, 0.082], [0.067, 0.0]]
  - {type: polyline, name: hopper_left, points: [[-0.020, 0.251], [-0.090, 0.401]], material: steel}
  - {type: polyline, name: hopper_right, points: [[0.020, 0.251], [0.090, 0.401]], material: steel}
  - {type: polyline, name: lid, points: [[-0.020, 0.251], [0.020, 0.251]], material: steel, remove_at: 0.45}
particles:
  - {type: list, material: sand, radius: 0.0025, positions: [[0.0, 0.2535]]}
sources:
  - {type: line, name: fill, material: sand, radius: 0.0025, from: [-0.080, 0.392], to: [0.080, 0.392], points: 30,
     rate: 2000, velocity: [0, -1.0], count: 519, seed: 11}
probes:
  pile:
    box: {lo: [-0.060, 0.007], hi: [0.060, 0.082]}
    bin_width: 0.005
    profile_range: [-0.080, 0.080]
    rest_speed: 0.05
    overlap_every: 200
stop:
  at_rest: {after: 0.6, energy_per_particle: 3.0e-10, hold: 0.05, every: 100}
neighbor: {max_radius: 0.0025}
output: {thermo_every: 10000, final_state: false}
