#!/usr/bin/python3
"""Draw the force chains of a snapshot written with `output.contacts: true` (its /contacts group,
include/sandshot/io/contact_network.hpp) to PNG: a line between the two centres of every touching pair,
its width and colour the pair's normal force (compression from light to dark red, net tension, where
cohesion pulls harder than the contact pushes, in blue), over the particles in light grey.

  plot_force_chains.py SNAPSHOT.h5 OUT.png [--case CASE.yaml] [--xlim X0 X1] [--ylim Y0 Y1] [--title TEXT]

--case draws the case's walls (plot_snapshot.py's draw_case). 3-D snapshots are projected on x-y.
Prints the number of pairs, the largest force and the mean force per pair. Uses Debian's python3-h5py
and python3-matplotlib.
"""
import argparse
import os
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

from sandshot_tools import draw_case  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("snapshot")
    ap.add_argument("png")
    ap.add_argument("--case", default=None, help="case file whose walls are drawn")
    ap.add_argument("--xlim", type=float, nargs=2, default=None)
    ap.add_argument("--ylim", type=float, nargs=2, default=None)
    ap.add_argument("--title", default=None)
    a = ap.parse_args()
    try:
        f = h5py.File(a.snapshot, "r")
        x, r = f["particles/x"][:], f["particles/radius"][:]
        c = f["contacts"]
        ends, fn = c["ends"][:], c["force_normal"][:]
        time = float(f.attrs["time"])
    except (OSError, KeyError) as e:
        sys.exit(f"plot_force_chains: {a.snapshot}: no particles or no /contacts ({e}); run with output.contacts: true")
    segments = ends.reshape(-1, 2, 3)[:, :, :2]
    fig, ax = plt.subplots(figsize=(8, 6), dpi=150)
    if len(x):
        ax.add_collection(EllipseCollection(2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x[:, :2],
                                            offset_transform=ax.transData, facecolors="0.88", edgecolors="0.75",
                                            linewidths=0.2))
    f_max = float(np.max(np.abs(fn))) if len(fn) else 1.0
    if len(fn):
        comp = fn > 0
        lines = LineCollection(segments[comp], linewidths=0.3 + 3.0 * fn[comp] / f_max, cmap="Reds")
        lines.set_array(fn[comp])
        lines.set_clim(0, f_max)
        ax.add_collection(lines)
        fig.colorbar(lines, ax=ax, label="normal force, compression (N)", shrink=0.8)
        if np.any(~comp):
            ax.add_collection(LineCollection(segments[~comp], linewidths=0.3 + 3.0 * -fn[~comp] / f_max, colors="tab:blue",
                                             label="net tension (cohesion)"))
    if a.case:
        draw_case(ax, a.case, labels=False)
    if a.xlim:
        ax.set_xlim(*a.xlim)
    elif len(x):
        ax.set_xlim(x[:, 0].min() - 2 * r.max(), x[:, 0].max() + 2 * r.max())
    if a.ylim:
        ax.set_ylim(*a.ylim)
    elif len(x):
        ax.set_ylim(x[:, 1].min() - 2 * r.max(), x[:, 1].max() + 2 * r.max())
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    tension = int(np.sum(fn <= 0))
    ax.set_title(a.title or f"force chains, t = {time:.3g} s: {len(fn)} contacts ({tension} in net tension)")
    fig.savefig(a.png, bbox_inches="tight")
    mean = float(np.mean(fn)) if len(fn) else 0.0
    print(f"plot_force_chains: wrote {a.png}: {len(fn)} contacts ({tension} in net tension), largest normal force "
          f"{f_max:.4g} N, mean {mean:.4g} N")


if __name__ == "__main__":
    main()
