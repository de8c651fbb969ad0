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


def draw_case(ax, case_file, labels):
    """Walls (black) and probe regions (red boxes) of a case, in the x-y plane."""
    import yaml
    with open(case_file) as f:
        c = yaml.safe_load(f)
    lo, hi = c["domain"]["lo"], c["domain"]["hi"]
    for w in c.get("walls", []) or []:
        t = w.get("type")
        if t == "polyline":
            pts = np.array(w["points"], dtype=float)
            if w.get("closed"):
                pts = np.vstack([pts, pts[:1]])
            ax.plot(pts[:, 0], pts[:, 1], "k-", lw=1.5)
        elif t == "polygon":
            pts = np.array(w["vertices"], dtype=float)
            pts = np.vstack([pts, pts[:1]])
            ax.plot(pts[:, 0], pts[:, 1], "k-", lw=1.0)
        elif t == "box":
            (x0, y0), (x1, y1) = w["lo"][:2], w["hi"][:2]
            ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k-", lw=1.5)
        elif t == "plane":
            p, n = np.array(w["point"][:2], float), np.array(w["normal"][:2], float)
            d = np.array([-n[1], n[0]])
            span = max(hi[0] - lo[0], hi[1] - lo[1])
            q = np.array([p - span * d, p + span * d])
            ax.plot(q[:, 0], q[:, 1], "k-", lw=1.5)
    for name, r in ((c.get("probes") or {}).get("regions") or {}).items():
        (x0, y0), (x1, y1) = r["lo"][:2], r["hi"][:2]
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "-", color="tab:red", lw=0.8)
        if labels:
            ax.text(0.5 * (x0 + x1), 0.5 * (y0 + y1), name, color="tab:red", fontsize=6, ha="center", va="center")
    for s in c.get("sources", []) or []:
        if "from" in s and "to" in s:
            ax.plot([s["from"][0], s["to"][0]], [s["from"][1], s["to"][1]], "-", color="tab:green", lw=2,
                    label=f"source {s.get('name', '')}")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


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
