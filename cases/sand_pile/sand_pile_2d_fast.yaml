# FAST variant (E = 1e8 Pa) of the seed paper's sand-pile rig (Sections 2.5, 4.4, 4.5; Fig. 5) in 2-D, with the paper's material
# (Table 2: R = 1 mm, 2-D density 1720 kg/m^3, E = 17 GPa, nu = 0.3, e = 0.01, mu_pp = 0.5,
# mu_pw = 0.35, mu_r,pp = 0.3, W_pp = 0.5 J/m^2; particle-wall rolling friction and cohesion "not
# applied", Table 3). The hopper is filled from a line of 100 points above it (Section 4.4), the
# sand settles on the orifice lid, the lid is removed instantly at t = 0.60 s, and the run stops
# when the sand is at rest; observables.json gets h_p (paper: 0.054 +- 0.002 m), the pile profile
# and the masses in and outside the box.
#
# Geometry (mm, y up, x = 0 the rig's axis; reading of the text in cases/README.md "Sand pile"):
#   table (plane) y = 0; box: 7 mm bottom and walls, inside 120 wide (x = +-60), outside 134 wide
#   (x = +-67), 82 high: floor y = 7, rim y = 82; hopper: straight sloped sides from the orifice
#   (x = +-20, y = 251 = rim + h1 169) to the top (x = +-90, y = 401 = orifice + h2 150); lid: the
#   orifice segment, removed at t = 0.60 s.
# With E = 17 GPa the time step is ~0.45 us: this full-stiffness run is long (hours on one core);
# sand_pile_2d_fast.yaml is the same case with E = 1e8 Pa.
dimension: 2
domain: {lo: [-0.25, -0.01], hi: [0.25, 0.45]}
time: {end: 4.0, dt: auto, max_impact_speed: 2.5, collision_steps: 20}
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
  - {type: polyline, name: lid, points: [[-0.020, 0.251], [0.020, 0.251]], material: steel, remove_at: 0.60}
# One grain resting on the lid: the engine sizes the time step from the initial particles (with only
# neighbor.min_radius it would also count the wall-only steel as particles); it is part of the fill.
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.0, 0.252]]}
sources:
  - type: line
    name: fill
    material: sand
    radius: 0.001
    from: [-0.083, 0.395]
    to: [0.083, 0.395]
    points: 100
    rate: 10000
    velocity: [0, -1.0]
    count: 3399
    seed: 11
probes:
  pile:
    box: {lo: [-0.060, 0.007], hi: [0.060, 0.082]}
    bin_width: 0.002
    profile_range: [-0.080, 0.080]
    rest_speed: 0.05
    overlap_every: 500
stop:
  at_rest: {after: 0.9, energy_per_particle: 2.0e-11, hold: 0.05, every: 200}
neighbor: {max_radius: 0.001}
output: {thermo_every: 20000, final_state: true}
