#!/usr/bin/python3
"""Pictures of one DISAMATIC shot (a finished `sandshot run` of a chamber case):

    plot_shot.py OUT --case CASE.yaml [--pressure 2.0bar | --t8 0.25 --t8-label "inlet design"]

  OUT/filling.png  the filling times t1..t8 (first particle, and the robust fill-fraction variant) beside
                   the measured t8 of the pressure, and the fill fraction of each cavity against time
  OUT/flow.png     particles coloured by speed on the paper's 0-16 m/s scale at t2, t4 and t6 (the
                   snapshots nearest those times; like the paper's Figs. 15-17), walls and probe boxes drawn
"""
import argparse
import glob
import json
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from sandshot_tools import draw_case  # noqa: E402

MEASURED_T8 = {"2.0bar": 0.74, "2.5bar": 0.65, "3.0bar": 0.64}


def val(obs, name):
    v = obs.get(name, {}).get("value")
    return np.nan if v is None else float(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--case", required=True)
    ap.add_argument("--pressure", default=None, help="2.0bar, 2.5bar or 3.0bar: draw its measured t8 (full-size chamber)")
    ap.add_argument("--t8", type=float, default=None, help="a reference t8 to draw instead (e.g. the inlet's design t8)")
    ap.add_argument("--t8-label", default="reference t8")
    a = ap.parse_args()
    with open(os.path.join(a.out, "observables.json")) as f:
        obs = json.load(f)
    ks = np.arange(1, 9)
    first = [val(obs, f"t{k}") for k in ks]
    robust = [val(obs, f"t{k}_robust") for k in ks]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=120)
    ax.plot(ks, first, "o-", label="simulated: first particle (paper's definition)")
    ax.plot(ks, robust, "s--", mfc="none", label="simulated: robust (fill fraction)")
    if a.pressure in MEASURED_T8:
        ax.plot([8], [MEASURED_T8[a.pressure]], "k*", ms=12, label=f"measured t8 ({a.pressure})")
    if a.t8 is not None:
        ax.plot([8], [a.t8], "k*", ms=12, label=a.t8_label)
    ax.set_xticks(ks, [f"t{k}" for k in ks])
    ax.set_ylabel("time (s)")
    ax.set_title("filling times")
    ax.legend(fontsize=7)
    for name, o in obs.items():
        if name.startswith("fill_") and isinstance(o, dict) and "t" in o:
            t = np.array(o["t"], float)
            v = np.array([np.nan if x is None else x for x in o["value"]], float)
            bx.plot(t, v, label=name[5:])
    bx.set_xlabel("t (s)")
    bx.set_ylabel("fill fraction (solid fraction / packing reference)")
    bx.set_title("fill fraction per region")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "filling.png"))
    print("plot_shot: wrote", os.path.join(a.out, "filling.png"))

    snaps = []
    for p in glob.glob(os.path.join(a.out, "snapshots", "snap-*.h5")):
        with h5py.File(p, "r") as f:
            snaps.append((float(f.attrs["time"]), p))
    if not snaps:
        print("plot_shot: no snapshots in", a.out, "- set output.snapshot_every for flow pictures")
        return 0
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.8), dpi=120)
    coll = None
    for ax, ev in zip(axes, ("t2", "t4", "t6")):
        te = val(obs, ev)
        if not np.isfinite(te):
            ax.set_title(f"{ev}: not reached")
            draw_case(ax, a.case, labels=False)
            continue
        t, p = min(snaps, key=lambda s: abs(s[0] - te))
        with h5py.File(p, "r") as f:
            x, v, r = f["particles/x"][:], f["particles/v"][:], f["particles/radius"][:]
        speed = np.linalg.norm(v, axis=1)
        coll = EllipseCollection(2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x[:, :2],
                                 offset_transform=ax.transData, cmap="jet")
        coll.set_array(speed)
        coll.set_clim(0, 16)
        ax.add_collection(coll)
        draw_case(ax, a.case, labels=False)
        ax.set_aspect("equal")
        ax.set_title(f"{ev} = {te:.3f} s (snapshot t = {t:.3f} s)", fontsize=9)
    if coll is not None:
        fig.colorbar(coll, ax=axes, label="speed (m/s)", shrink=0.8)
    fig.savefig(os.path.join(a.out, "flow.png"), bbox_inches="tight")
    print("plot_shot: wrote", os.path.join(a.out, "flow.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
