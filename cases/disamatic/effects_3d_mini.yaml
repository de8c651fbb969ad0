# Effects catalogue of the 3-D quarter-scale slice (chamber_3d_mini.yaml, R = 2 mm, depth D = 20 mm
# periodic) for `sandshot diagnose` (cases/README.md "Diagnosis"): the 2-D catalogue's effects
# (effects_mini.yaml: the same priors, scaled alike) plus one that only a 3-D slice has: the chamber's
# front and back walls. A slice with periodic depth is a slab of an infinitely deep chamber; the real
# chamber is 0.60 m deep between two steel walls that rub the sand (at R = 2 mm the slice is 5 diameters:
# a wall's share of the sand is large). The effect replaces the periodic depth by two flat walls at
# z = 0 and z = D with their own particle-wall friction, the parameter. Its "off" (baseline 0) is the
# base model, the periodic slice: at friction 0 the walls still order the first layer of spheres against
# them, which periodic depth does not (an approximation of the diagnosis's "off", as still air is for
# air drag; measured on seed 3: frictionless walls moved the robust times by -4..+4 % and the final
# fill by a third of what friction 0.6 does, cases/README.md). Prior 0 .. 0.6: sand on polished to
# rough steel (the case's own sand-steel friction is 0.35).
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
  front_back_walls:
    description: >-
      friction on the chamber's front and back walls instead of periodic depth: two planes at z = 0 and
      z = D = 0.02 m of their own material (steel's elastic constants), sand-wall friction the parameter,
      the case's sand-steel restitution
    set:
      - "domain.periodic=[false, false, false]"
      - "materials.side_steel={youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}"
      - "interactions.+={materials: [sand, side_steel], restitution: 0.01, friction: {value}}"
      - "walls.+={type: plane, name: front_wall, material: side_steel, point: [0, 0, 0], normal: [0, 0, 1]}"
      - "walls.+={type: plane, name: back_wall, material: side_steel, point: [0, 0, 0.02], normal: [0, 0, -1]}"
    parameter: {name: mu_side, unit: "1", prior: [0, 0.6], baseline: 0}
