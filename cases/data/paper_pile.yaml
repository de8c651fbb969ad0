# The sand-pile measurement of the seed paper alone (the h_p entry of paper_observations.yaml), for
# `sandshot diagnose --case cases/sand_pile/...`: one number, so there is nothing to hold out.
format: sandshot-observations/1
source: "Dahl et al., DEM of the DISAMATIC sand shot (seed paper), Section 4.5, Fig. 8"
observables:
  h_p:
    value: 0.054
    unit: m
    uncertainty: 0.002
    region: pile
    realizations: 3
    source: "Section 4.5, Fig. 8: mean of three sand-pile experiments, sigma = 2 mm"
