#!/usr/bin/python3
"""Estimated core-hours of every run of the paper's matrices (cases/README.md "Cost table").

    cases/tools/cost_table.py [--bin build/release/sandshot] [--rate-2d-pile R] [--rate-2d-chamber R] [--rate-3d R]
                              [--rate-3d-pile R]

core-hours = particle-steps / (measured particle-steps per second per core) / 3600, with
  particle-steps = N_mean x steps to the case's end time (`sandshot check` prints the steps; a pile that comes to
  rest earlier stops earlier, so pile figures are upper bounds), and
  N_mean = the fill for a pile (all injected in the first 0.34 s); for a shot N_full (t_end - t8 / 2) / t_end
  (filling at a constant rate to t8, then full), N_full = phi_bed A D / (particle volume).
The rates are measured on this project's 2-vCPU VM, one rank per run (their sources below); a cluster core
differs. The paper presets are costed at the fast presets' measured rates: the work per particle-step does not
depend on E, and the stiffer runs rebuild their neighbour lists less often per step, so they are upper bounds.
Prints a markdown table.
"""
import argparse
import math
import os
import sys

from sandshot_tools import (PHI_BED, PHI_BED_3D, RATE_PER_CORE, ROOT, T8, areas, check, core_hours, default_bin,
                            geometry, mean_particles_of_shot, million_depth)

# Measured rates (particle-steps / s / core) on this project's 2-vCPU VM (cases/results/cost.md):
RATE_2D_PILE = 3.8e6     # sand_pile_2d_fast W 0.5 mu_r 0.3: 3394 discs x 1,512,000 steps / 1343 s (study pile2d)
RATE_2D_CHAMBER = 7.6e6  # chamber_2d_fast_2.0bar: 925,895 steps in 1028 s x N_full 8428 (the formula below), i.e. per full-chamber disc
RATE_3D = RATE_PER_CORE  # 2.6e6, the 3-D fast 2.0 bar shot to 0.561 s: 1.377e10 particle-steps in 2661 s on 2 ranks (the headline
                         # slice's cost in make_chamber.py; the million segment's pre-filled lattice ran at 6.2e6)
RATE_3D_PILE = 3.6e6     # sand_pile_3d_fast mu_r 0.3 (E 1e8): thermo lines from step 280,000 to 636,847 (t 0.43-0.99 s,
                         # the discharge) gave 3.3-3.9e6 on 1 rank with a core of its own (a second 1-rank job on the other);
                         # 1.3e6 before, from sand_pile_3d_small with 3-4 jobs sharing the 2 cores


def steps_to_end(bin_, case):
    try:
        return check(case, bin_).steps
    except RuntimeError as e:
        sys.exit(f"cost_table: {e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=default_bin())
    ap.add_argument("--rate-2d-pile", type=float, default=RATE_2D_PILE)
    ap.add_argument("--rate-2d-chamber", type=float, default=RATE_2D_CHAMBER)
    ap.add_argument("--rate-3d", type=float, default=RATE_3D)
    ap.add_argument("--rate-3d-pile", type=float, default=RATE_3D_PILE)
    a = ap.parse_args()
    rows = []

    def add(case, runs, n_mean, rate, note):
        steps = steps_to_end(a.bin, os.path.join(ROOT, case))
        ch = core_hours(n_mean, steps, rate)
        rows.append((case, runs, n_mean, steps, rate, ch, note))

    for case in ("sand_pile_2d_fast", "sand_pile_2d"):
        add(f"cases/sand_pile/{case}.yaml", "12 (Table 2 grid)" if "fast" in case else "1 (calibrated point)",
            3400, a.rate_2d_pile, "fill 3399 discs + 1")
    for case, n in (("sand_pile_3d_small", 4663), ("sand_pile_3d_fast", 18653)):
        add(f"cases/sand_pile/{case}.yaml", "3 (mu_r 0.2-0.4)", n, a.rate_3d_pile, "fill")
    for p, t8 in T8.items():
        for kind, R, dim, D in (("2d_fast", 0.0025, 2, None), ("2d", 0.001, 2, None), ("3d_fast", 0.0025, 3, 0.025),
                                ("3d_million", 0.001, 3, million_depth(0.001)[0])):
            A = sum(areas(geometry(1.0, None, R)))
            n_full = PHI_BED * A / (math.pi * R ** 2) if dim == 2 else PHI_BED_3D * A * D / (4 / 3 * math.pi * R ** 3)
            end = t8 + 0.15
            case = f"cases/disamatic/chamber_{kind}_{p}.yaml"
            if dim == 2:  # the 2-D rate is per full-chamber disc already (measured on a whole shot)
                add(case, "2 (mu_s 0.50, 0.75)" if "fast" in kind else "1", n_full, a.rate_2d_chamber,
                    f"N_full {n_full:.3g}")
            else:
                add(case, "2 (mu_s 0.50, 0.75)" if "fast" in kind else "1", mean_particles_of_shot(n_full, t8, end), a.rate_3d,
                    f"N_full {n_full:.3g}")
    print("| case | runs | N (mean) | steps to end | rate (p-steps/s/core) | core-hours per run | note |")
    print("|---|---|---|---|---|---|---|")
    for case, runs, n, steps, rate, ch, note in rows:
        print(f"| `{case}` | {runs} | {n:.3g} | {steps:.3g} | {rate:.2g} | {ch:.3g} | {note} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
