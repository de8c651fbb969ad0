# Effects catalogue of the 2-D sand-pile cases for `sandshot diagnose` (cases/README.md "Diagnosis"):
# the --set assignments of each effect ({value} = its parameter), the prior range and the baseline (off).
# Interactions: 0 = (sand, sand), 1 = (sand, steel), as in the case files.
format: sandshot-effects/1
seed_keys: [seed, sources.0.seed]
effects:
  bridge_range:
    description: cohesion acting beyond contact (liquid bridges of the bentonite-water binder), rupture gap / R_eq
    set: ["interactions.0.bridge_range={value}"]
    parameter: {name: rupture_gap, unit: "1", prior: [0, 0.3], baseline: 0}
  wall_cohesion:
    description: particle-wall cohesion (the sand sticks to the box floor and walls; Table 3 leaves it out)
    set: ["interactions.1.cohesion_energy={value}"]
    parameter: {name: W_pw, unit: J/m^2, prior: [0, 1.0], baseline: 0}
  wall_rolling:
    description: particle-wall rolling resistance (Table 3 leaves it out)
    set: ["interactions.1.rolling_friction={value}"]
    parameter: {name: mu_r_pw, unit: "1", prior: [0, 0.5], baseline: 0}
  # Model-form choices (issue of the paper's calibration): discrete entries, each variant a --set; the
  # baseline is the case's own setting. More forms plug in the same way (any --set variant).
  limit_force:
    description: the normal force that scales the Coulomb and rolling caps (contact.limit_force, cases/README.md "contact")
    choices:
      repulsive: ["contact.limit_force=repulsive"]
      hertz: ["contact.limit_force=hertz"]
      net: ["contact.limit_force=net"]
      hertz_pulloff: ["contact.limit_force=hertz_pulloff"]
    baseline: repulsive
  tension:
    description: whether the visco-elastic normal force may turn attractive at the end of a damped contact (contact.tension)
    choices:
      clipped: ["contact.tension=clipped"]
      allowed: ["contact.tension=allowed"]
    baseline: clipped
  # The model forms of the paper's tool (cases/README.md "contact", "two_d_body"; measured one by one in
  # cases/results/sand_pile.md).
  rolling_radius:
    description: the lever of the rolling torque between particles, R_i R_j/(R_i + R_j) (the seed's R_eq) or twice it (the tool's harmonic mean)
    choices:
      reduced: ["contact.rolling_radius=reduced"]
      harmonic: ["contact.rolling_radius=harmonic"]
    baseline: reduced
  rolling_model:
    description: rolling resistance below its cap, a spring-dashpot (Ai's model C) or the full cap against any rolling (model A, the seed's Eq. 11)
    choices:
      elastic: ["contact.rolling_model=elastic"]
      constant_torque: ["contact.rolling_model=constant_torque"]
    baseline: elastic
  damping:
    description: the normal damping coefficient, the one that produces e with clipped tension or the tool's sqrt(5) beta(e)
    choices:
      exact: ["contact.damping=exact"]
      tool: ["contact.damping=tool"]
    baseline: exact
  two_d_body:
    description: a 2-D particle's mass and inertia, a disc of thickness 2R or a sphere moving in the plane (2-D cases only)
    choices:
      cylinder: ["two_d_body=cylinder"]
      sphere: ["two_d_body=sphere"]
    baseline: cylinder
