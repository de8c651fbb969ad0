# Peer benchmark "bed": the settled cohesive bed of shared/peer-bench (read from its LAMMPS data
# file), the paper's full model, the decks' time step. run.sh sets the data file, the box and the
# step counts. Walls are not cohesive, to match the peer decks.
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.0594, 0.1008, 0.0594], periodic: [true, false, true]}
# dt = 5e-7 s is the decks' step (26 % of the Rayleigh time); it resolves a 2 m/s Hertz impact in
# about 18 steps, fewer than our default 50, hence force_dt.
time: {steps: 2100, dt: 5.0e-7, max_impact_speed: 2.0, force_dt: true}
gravity: [0, -9.81, 0]
materials:
  sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.3, density: 2100}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}
contact: {limit_force: repulsive, tension: clipped}
interactions:
  - {materials: [sand, sand], restitution: 0.01, friction: 0.5, rolling_friction: 0.3, cohesion_energy: 0.3}
  - {materials: [sand, steel], restitution: 0.01, friction: 0.35, rolling_friction: 0.3}
walls:
  - {type: plane, name: floor, point: [0, 0, 0], normal: [0, 1, 0], material: steel}
particles:
  - {type: lammps_data, file: ../../../shared/peer-bench/data/bed32k.data, material: sand}
neighbor: {skin: 0.0002}
output: {thermo_every: 1000000, final_state: false, timed_from_step: 100}
