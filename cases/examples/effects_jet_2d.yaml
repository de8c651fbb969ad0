# The 2-D pile of pile_2d.yaml with the diagnosis effects switched on (cases/README.md, "Effects"):
# an air jet from a slot at the top, liquid bridges between grains, cohesion and rolling
# resistance at the walls.
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {end: 0.5, dt: auto}
gravity: [0, -9.81]
seed: 12345
materials:
  sand: {youngs_modulus: 1.0e8, poisson_ratio: 0.3, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5, rolling_friction: 0.1, cohesion_energy: 0.05, bridge_range: 0.1}
  - {materials: [sand, steel], restitution: 0.5, friction: 0.3, rolling_friction: 0.1, cohesion_energy: 0.05}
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
effects:
  air_drag:
    gas: {density: 1.2, viscosity: 1.8e-5}
    law: di_felice
    porosity: 1.0
    field:
      kind: jet
      slot_center: [0.05, 0.1]
      slot_width: 0.01
      direction: [0, -1]
      speed: 10.0
      spread: 8.0
      profile: top_hat
      length: 0.1
      vent_band: 0.01
      start: 0.0
      ramp: 0.05
output: {thermo_every: 1000, snapshot_every: 5000, final_state: true}
