# Effects catalogue of the quarter-scale study chamber (chamber_2d_mini.yaml) for `sandshot diagnose`
# (cases/README.md "Diagnosis"): each effect's --set assignments with {value} = its parameter, the
# parameter's prior range and its "off" value (the base model). Priors are physically reasonable ranges
# for green sand in a sand shot, scaled like the case (cohesion x (R / 1 mm)^2 = x4 at R = 2 mm).
format: sandshot-effects/1
seed_keys: [seed, sources.0.seed]
effects:
  air_drag:
    description: >-
      the compressed air blown in with the sand: a planar jet from the slot to the floor (one-way Di Felice
      drag, prescribed field, 10 degree spread), its speed at the slot the parameter (air expanding from
      2-3 bar leaves the shot head at up to ~100 m/s; on 2 mm grains only speeds well above the sand's
      3 m/s matter: measured on this case, 40 m/s moves t1 by -6 %, 80 m/s by -22 %). At 0 the air is
      still and its drag on grains at <= 4 m/s is <= 4 % of their weight: the diagnosis uses the base runs
      for 0 (a difference below the seed-to-seed noise)
    set: ["effects.air_drag={gas: {density: 1.2, viscosity: 1.8e-5}, law: di_felice, porosity: 1.0, field: {kind: jet, slot_center: [0.06, 0.125], slot_width: 0.02, direction: [0, -1], speed: {value}, spread: 10, length: 0.125}}"]
    parameter: {name: jet_speed, unit: m/s, prior: [0, 100], baseline: 0}
  wall_cohesion:
    description: particle-wall cohesion (JKR work of adhesion against the steel walls and ribs)
    set: ["interactions.1.cohesion_energy={value}"]
    parameter: {name: W_pw, unit: J/m^2, prior: [0, 4], baseline: 0}
  wall_rolling:
    description: particle-wall rolling resistance
    set: ["interactions.1.rolling_friction={value}"]
    parameter: {name: mu_r_pw, unit: "1", prior: [0, 0.5], baseline: 0}
  bridge_range:
    description: cohesion acting beyond contact (liquid bridges of the bentonite-water binder), rupture gap / R_eq
    set: ["interactions.0.bridge_range={value}"]
    parameter: {name: rupture_gap, unit: "1", prior: [0, 0.3], baseline: 0}
