# Reference filling times of the small chamber (cases/disamatic/chamber_2d_mini.yaml) for the CI test
# tests/cases/check_chamber.py: an ensemble of 6 inlet-noise seeds (seed and sources.0.seed = 100..105),
# made with: mpirun -np 2 sandshot observe cases/disamatic/chamber_2d_mini.yaml --seeds 6 --seed-base 100 --noise s=0 ...
# mean and sd (sample) over the seeds, in s. The test runs the case's own seed (3).
reference:
  t1_robust: {mean: 0.06427, sd: 0.00283}
  t1: {mean: 0.05182, sd: 0.00637}
  t2_robust: {mean: 0.07575, sd: 0.00727}
  t2: {mean: 0.07575, sd: 0.00727}
  t3_robust: {mean: 0.12302, sd: 0.01056}
  t3: {mean: 0.11798, sd: 0.01064}
  t4_robust: {mean: 0.12772, sd: 0.00803}
  t4: {mean: 0.12772, sd: 0.00803}
  t5_robust: {mean: 0.16233, sd: 0.00684}
  t5: {mean: 0.15964, sd: 0.00723}
  t6_robust: {mean: 0.17133, sd: 0.01032}
  t6: {mean: 0.17133, sd: 0.01032}
  t7_robust: {mean: 0.22118, sd: 0.01072}
  t7: {mean: 0.20718, sd: 0.00872}
  t8_robust: {mean: 0.25984, sd: 0.00700}
  t8: {mean: 0.25984, sd: 0.00700}
