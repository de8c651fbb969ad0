#!/usr/bin/python3
"""Render a particle snapshot (final.h5, a checkpoint or snapshot file) to PNG, coloured by speed.

  plot_snapshot.py FILE.h5 OUT.png [--vmax 16] [--title TEXT] [--case CASE.yaml]
  plot_snapshot.py --case CASE.yaml --geometry OUT.png      # the case's walls and probe regions only

With --case the walls (2-D polylines and planes; 3-D polygons and boxes, projected on x-y) and the
probe regions of the case are drawn too.

2-D runs are drawn as discs of their true radius in the x-y plane; 3-D runs are projected onto
x-y (drawn back to front along z). Uses Debian's python3-h5py and python3-matplotlib.
"""
import argparse
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from sandshot_tools import draw_case  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("snapshot", nargs="?")
    ap.add_argument("png", nargs="?")
    ap.add_argument("--case", default=None, help="case file whose walls and probe regions are drawn")
    ap.add_argument("--geometry", default=None, metavar="PNG", help="draw only the case geometry to this file")
    ap.add_argument("--vmax", type=float, default=None, help="top of the colour scale (m/s); default: max speed")
    ap.add_argument("--title", default=None)
    a = ap.parse_args()
    if a.geometry:
        if not a.case:
            sys.exit("plot_snapshot: --geometry needs --case")
        fig, ax = plt.subplots(figsize=(7, 7), dpi=120)
        draw_case(ax, a.case, labels=True)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(a.title or f"{a.case}: walls and probe regions")
        fig.savefig(a.geometry, bbox_inches="tight")
        print(f"plot_snapshot: wrote {a.geometry}")
        return
    if not a.snapshot or not a.png:
        ap.error("give SNAPSHOT and PNG (or --case with --geometry)")
    try:
        f = h5py.File(a.snapshot, "r")
        g = f["particles"]
        x = g["x"][:]
        v = g["v"][:]
        r = g["radius"][:]
        time = float(f.attrs.get("time", np.nan))
    except (OSError, KeyError) as e:
        sys.exit(f"plot_snapshot: {a.snapshot}: cannot read particles ({e})")
    speed = np.linalg.norm(v, axis=1) if len(v) else np.zeros(0)
    order = np.argsort(x[:, 2]) if len(x) else np.zeros(0, dtype=int)
    fig, ax = plt.subplots(figsize=(7, 7), dpi=120)
    vmax = a.vmax if a.vmax is not None else (float(speed.max()) if len(speed) and speed.max() > 0 else 1.0)
    if len(x):
        coll = EllipseCollection(2 * r[order], 2 * r[order], np.zeros(len(order)), units="xy",
                                 offsets=x[order, :2], offset_transform=ax.transData, cmap="jet")
        coll.set_array(speed[order])
        coll.set_clim(0, vmax)
        ax.add_collection(coll)
        fig.colorbar(coll, ax=ax, label="speed (m/s)", shrink=0.8)
        pad = 2 * r.max()
        ax.set_xlim(x[:, 0].min() - pad, x[:, 0].max() + pad)
        ax.set_ylim(x[:, 1].min() - pad, x[:, 1].max() + pad)
    if a.case:
        draw_case(ax, a.case, labels=False)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(a.title or f"{a.snapshot}: {len(x)} particles, t = {time:.4g} s")
    fig.savefig(a.png, bbox_inches="tight")
    print(f"plot_snapshot: wrote {a.png}")


if __name__ == "__main__":
    main()
