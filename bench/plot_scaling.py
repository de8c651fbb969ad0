#!/usr/bin/python3
"""Plot bench/scaling.sh CSVs: parallel efficiency and throughput (particle-steps/s, total and per core)
against ranks, plus the phase shares, to one PNG.

    bench/plot_scaling.py OUT.png CSV [CSV ...]     (label = CSV file name, e.g. scaling-strong-bed)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) if r[k] != "" else float("nan") for r in rows] for k in rows[0]} if rows else None


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    png, paths = sys.argv[1], sys.argv[2:]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    allranks = set()
    for path in paths:
        d = load(path)
        if d is None:
            continue
        lab = os.path.splitext(os.path.basename(path))[0].replace("scaling-", "")
        r = d["ranks"]
        allranks.update(int(x) for x in r)
        ax[0].plot(r, d["efficiency"], "o-", label=lab)
        l1, = ax[1].plot(r, d["psteps_per_s"], "o-", label=f"{lab} total")
        ax[1].plot(r, d["psteps_per_s_core"], "s--", color=l1.get_color(), label=f"{lab} per core")
        bottom = [0.0] * len(r)
        for key, hatch in (("pair", ""), ("neigh", "//"), ("comm", ".."), ("modify", "xx"), ("other", "--")):
            x = [ri + (paths.index(path) - (len(paths) - 1) / 2) * 0.25 for ri in r]
            ax[2].bar(x, d[key], 0.22, bottom=bottom, hatch=hatch, label=f"{lab} {key}",
                      edgecolor="k", linewidth=0.5)
            bottom = [b + v for b, v in zip(bottom, d[key])]
    ax[0].axhline(1.0, color="gray", lw=0.8)
    ax[0].set(xlabel="ranks", ylabel="parallel efficiency (per-core throughput / 1 rank)", title="efficiency")
    ax[0].set_ylim(0, 1.2)
    ax[1].set(xlabel="ranks", ylabel="particle-steps / s", title="throughput")
    ax[2].set(xlabel="ranks", ylabel="share of summed phase time", title="phases (Pair, Neigh, Comm, Modify, Other)")
    for a in ax:
        a.set_xticks(sorted(allranks))
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("sandshot scaling (noisy 2-vCPU VM)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(png)


if __name__ == "__main__":
    main()
