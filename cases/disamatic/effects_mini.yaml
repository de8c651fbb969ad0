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
      drag, prescribed field, 10 degree spread), its speed at the slot the parameter (a CHOICE of prior:
      Bernoulli for 2 bar gives sqrt(2 dp / rho) ~ 400 m/s, choked at ~340; the air's speed in the
      sand-laden head is not measured, and 100 m/s is taken as the upper end. On 2 mm grains only speeds
      well above the sand's 3 m/s matter: on this case, one seed pair each, 40 m/s moved t1 by -6 %,
      80 m/s by -22 %). At 0 the air is still and its drag on grains at 3-4 m/s is 8-13 % of their
      weight (Di Felice, porosity 1, R = 2 mm, rho = 1720; terminal velocity 12.1 m/s), yet the
      diagnosis uses the base runs (no air) for 0: an approximation, checked only on one seed, where t8
      was 0.258 s without air and 0.254 s in still air (seed-to-seed sd 0.0065 s)
    set: ["effects.air_drag={gas: {density: 1.2, viscosity: 1.8e-5}, law: di_felice, porosity: 1.0, field: {kind: jet, slot_center: [0.06, 0.125], slot_width: 0.02, direction: [0, -1], speed: {value}, spread: 10, length: 0.125}}"]
    parameter: {name: jet_speed, unit: m/s, prior: [0, 100], baseline: 0}
  air_darcy:
    description: >-
      the compressed air as a two-way coupled gas (effects.air_drag field kind darcy): solved every 0.1 ms
      on 5 mm cells through the sand's porosity, entering through the slot's roof cells at the parameter
      (superficial speed, the same prior as air_drag's jet) and leaving through vents in the floor (a
      CHOICE, as the jet's floor: the paper gives no vent positions); the ribs are impermeable. Unlike the
      jet, the air goes around the dense bed and pushes on it with the pressure gradient (cases/README.md
      "Air drag"). On this case at 60 m/s (seeds 3-6, against the base ensemble of tests/cases): robust t1
      17 ms, t4 15 ms (2.9 sd of the difference) and t8 3 ms earlier; the jet at 60 m/s (same seeds): t1 12 ms,
      t8 13 ms (2.9 sd) earlier, t4 unchanged (+0.3 ms)
    set: ["effects.air_drag={gas: {density: 1.2, viscosity: 1.8e-5}, field: {kind: darcy, speed: {value}, grid: {lo: [0, 0], hi: [0.12, 0.125]}, cell: 0.005, inlet: {lo: [0.048, 0.12], hi: [0.072, 0.125]}, vents: [{lo: [0, 0], hi: [0.12, 0.005]}], solids: [{lo: [0.105, 0.025], hi: [0.12, 0.03]}, {lo: [0.105, 0.05], hi: [0.12, 0.055]}, {lo: [0.105, 0.075], hi: [0.12, 0.08]}]}}"]
    parameter: {name: slot_gas_speed, unit: m/s, prior: [0, 100], baseline: 0}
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
  size_distribution:
    description: >-
      a particle size distribution instead of the monodisperse R = 2 mm: lognormal radii, median 2 mm,
      the sd of ln r the parameter, truncated to 1-4 mm (a CHOICE of prior 0-0.3: sieved foundry sands have
      a geometric sd of the grain size of ~1.3-1.6, i.e. sigma_ln ~0.25-0.45, but these coarse-grained 2 mm
      particles stand for parcels of grains, whose spread is smaller). The slot injects a distribution by
      random parking (cases/README.md "type: slot"), so the sizes delivered are those drawn; the time
      step follows the smallest radius (1 mm), 2.5x the base model's steps. At sigma 0 the effect is
      the base model's radius with parked instead of lattice rows (the diagnosis takes the base runs for
      it; 2 seeds differed from the base by at most 2.2 single-run sd per time)
    set: ["sources.0.radius=~", "sources.0.radius_distribution={kind: lognormal, median: 0.002, sigma: {value}, min: 0.001, max: 0.004}", "neighbor.max_radius=0.004"]
    parameter: {name: sigma_ln_r, unit: "1", prior: [0, 0.3], baseline: 0}
  # Model-form choices: discrete entries, each variant a --set; the baseline is the case's own setting.
  # On this case one run each (seed 3, against the base run): contact.limit_force=net moved robust t3, t4,
  # t5 by +25, +24, +21 ms and the t4 front's columns by up to +20 mm; hertz +17 ms on t3, t4;
  # tension=allowed +21 ms on t4 (the runs' sd is ~5-10 ms).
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
