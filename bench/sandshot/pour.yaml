# Peer benchmark "pour": settled pile plus a dilute stream falling at 2 m/s (shared/peer-bench),
# side walls at x = 0 and x = Lx, periodic z. The same model and step as bed.yaml.
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.0594, 0.4479, 0.0594], periodic: [false, false, true]}
time: {steps: 3100, dt: 5.0e-7, max_impact_speed: 2.0, force_dt: true}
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
  - {type: plane, name: left, point: [0, 0, 0], normal: [1, 0, 0], material: steel}
  - {type: plane, name: right, point: [0.0594, 0, 0], normal: [-1, 0, 0], material: steel}
particles:
  - {type: lammps_data, file: ../../../shared/peer-bench/data/pour50k.data, material: sand}
neighbor: {skin: 0.0002}
output: {thermo_every: 1000000, final_state: false, timed_from_step: 100}
