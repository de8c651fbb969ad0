# The seed paper's measurements (shared/seed/000_f44d7544d5246018.txt; transcribed in
# shared/data/disamatic_experiments.yaml) as an observations file: each named observable has the
# value, the unit and an uncertainty (one standard uncertainty, same unit), the source in the paper,
# and how the uncertainty was set. Names match the probes' names in observables.json. Format:
# cases/README.md, "Observations file".
format: sandshot-observations/1
source: "Dahl et al., DEM of the DISAMATIC sand shot (seed paper)"
observables:
  h_p:
    value: 0.054
    unit: m
    uncertainty: 0.002
    realizations: 3
    source: "Section 4.5, Fig. 8: mean of three sand-pile experiments, sigma = 2 mm, tolerance +-2.0 mm"
    uncertainty_basis: "the paper's standard deviation of the three experiments (equal to its stated laser-on-ruler tolerance)"
    case: cases/sand_pile/sand_pile_2d.yaml
  t8_2.0bar:
    value: 0.74
    unit: s
    uncertainty: 0.01
    source: "Section 5.1: chamber completely full, 2.0 bar"
    uncertainty_basis: &t8_basis >-
      read from 240 fps video (one frame = 4.2 ms) and the judgement of when the chamber is "completely
      full" (the last voids at the top close over a few frames); the times are printed to 0.01 s, so
      rounding alone is +-0.005 s (uniform: 0.003 s std). Combined: about 0.01 s (one standard
      uncertainty; not stated in the paper)
  t8_2.5bar:
    value: 0.65
    unit: s
    uncertainty: 0.01
    source: "Section 5.1: chamber completely full, 2.5 bar"
    uncertainty_basis: *t8_basis
  t8_3.0bar:
    value: 0.64
    unit: s
    uncertainty: 0.01
    source: "Section 5.1: chamber completely full, 3.0 bar"
    uncertainty_basis: *t8_basis
findings:        # qualitative, as the paper states them (not numbers to fit)
  - "Sand pile: higher cohesion (W_pp 0.7 vs 0.5 J/m^2) gives a higher 2-D pile at equal rolling resistance, but W_pp = 0.7 gives an unphysical pile shape (Section 4.5)"
  - "Sand pile: mu_s,pp 0.50 -> 0.75 changes h_p by less than 8 % in 2-D and 3-D (Section 4.5)"
  - "Sand pile: more water (more bentonite bonding) gives a higher, less conical pile (Section 4.5)"
  - "Calibrated 2-D: W_pp = 0.5 J/m^2, mu_r,pp = 0.3, mu_s,pp = 0.50 give h_p = 0.054 m; 3-D: W_pp = 0.3 J/m^2, mu_r,pp = 0.3 (Section 4.5)"
  - "Sand shot: t4 is consistently longer in the simulations than in the experiments (Section 6)"
  - "Sand shot: the simulated sand moves more dynamically in the vertical direction (stronger flow-front curvature) (Section 6)"
  - "Sand shot: 3-D predicts longer filling times than 2-D; 3-D scatters more, 2-D has more energy late at 3.0 bar (Sections 5.4, 6)"
  - "Sand shot: mu_s,pp 0.50 -> 0.75 changes the filling times by less than 10 %; particle-wall rolling resistance and cohesion by less than 5 % (Section 6)"
