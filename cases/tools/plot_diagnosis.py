#!/usr/bin/python3
"""Plots of a diagnosis (`sandshot diagnose` calls this): DIR/gap_map.png (rms normalised gap of the base
model per region and time window) and DIR/observables.png (observed values with their uncertainty, the
base model, and the verdict's effect at its fitted parameter, per component, in units of sigma).

    /usr/bin/python3 cases/tools/plot_diagnosis.py DIR
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(out):
    with open(os.path.join(out, "diagnosis.json")) as f:
        d = json.load(f)
    cells = d["gap_map"]
    regions = sorted({c["region"] for c in cells})
    windows = sorted({c["window"] for c in cells})
    grid = np.full((len(regions), len(windows)), np.nan)
    for c in cells:
        if c["rms_z"] is not None:
            grid[regions.index(c["region"]), windows.index(c["window"])] = c["rms_z"]
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(windows), 1.0 + 0.45 * len(regions)))
    im = ax.imshow(grid, cmap="magma_r", vmin=0, vmax=max(3.0, np.nanmax(grid) if np.isfinite(grid).any() else 3.0),
                   aspect="auto")
    ax.set_xticks(range(len(windows)), windows, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(regions)), regions, fontsize=8)
    for i in range(len(regions)):
        for j in range(len(windows)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.1f}", ha="center", va="center", fontsize=7,
                        color="white" if grid[i, j] > 2 else "black")
    fig.colorbar(im, ax=ax, label="rms z (gap / sigma)")
    v = d["verdict"]
    ax.set_title(f"base-model gap; verdict: {v['kind']}" + (f" ({v['effect']})" if v["effect"] else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "gap_map.png"), dpi=120)
    plt.close(fig)

    before = d["before"]["components"]
    best = None
    for e in d["effects"]:
        if e["name"] == v["effect"]:
            best = e
    labels = [c["component"] for c in before]
    y = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(7, 1.0 + 0.22 * len(labels)))
    zb = [c["z"] if c["z"] is not None else math.nan for c in before]
    ax.axvspan(-2, 2, color="0.9", label="|z| < 2")
    ax.plot(zb, y, "o", color="tab:red", label="base model")
    if best:
        za = [c["z"] if c["z"] is not None else math.nan for c in best["components"]]
        ax.plot(za, y, "s", color="tab:blue", mfc="none", label=f"{best['name']} = {best['fitted']:.3g} {best['unit']}")
    held = [c["set"] == "held-out" for c in before]
    ax.set_yticks(y, [("* " if h else "") + lab for lab, h in zip(labels, held)], fontsize=7)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("(simulated - observed) / sigma    (* = held out)")
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "observables.png"), dpi=120)
    plt.close(fig)
    print("wrote", os.path.join(out, "gap_map.png"), "and", os.path.join(out, "observables.png"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
