# Effects catalogue of the diagnosis's 3-D test bed (chamber_3d_bed.yaml: the 3-D mini, R = 2 mm, D = 20 mm,
# between frictionless front and back walls, cut at 0.17 s) for `sandshot diagnose` and the withheld-effect
# check (cases/README.md "Diagnosis"): effects_3d_mini.yaml's effects with the same priors, except that the
# front and back walls are already there, so their friction is an ordinary parameter whose 0 is the base
# model (on the periodic mini, friction 0 walls already differ from its "off", effects_3d_mini.yaml).
format: sandshot-effects/1
seed_keys: [seed, sources.0.seed]
effects:
  air_drag:
    description: >-
      the compressed air blown in with the sand: a planar jet from the slot to the floor (one-way Di Felice
      drag, prescribed field, 10 degree spread, the same at every z), its speed at the slot the parameter
      (prior as in effects_mini.yaml, a CHOICE)
    set: ["effects.air_drag={gas: {density: 1.2, viscosity: 1.8e-5}, law: di_felice, porosity: 1.0, field: {kind: jet, slot_center: [0.06, 0.125, 0], slot_width: 0.024, direction: [0, -1, 0], speed: {value}, spread: 10, length: 0.125}}"]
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
  side_wall_friction:
    description: >-
      friction of the sand on the chamber's front and back walls (the planes at z = 0 and z = D; in the real
      chamber two steel walls 0.60 m apart), prior 0 .. 0.6: sand on polished to rough steel (the case's own
      sand-steel friction is 0.35)
    set: ["interactions.2.friction={value}"]
    parameter: {name: mu_side, unit: "1", prior: [0, 0.6], baseline: 0}
