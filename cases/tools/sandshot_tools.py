"""What the tools of cases/tools/ share, so that none imports another tool as a library:

- the `sandshot` executable and what `sandshot check` prints about a case (its time-step limits, dt and the
  steps to the end): a tool that needs a case's time step asks the engine instead of re-deriving the
  contact law's E* and damping;
- writing (or, with --check, comparing) the generators' case files;
- the 5 % overlap rule that sizes the fast presets' Young's modulus;
- the reconstruction of the DISAMATIC chamber (seed paper Section 5): geometry, filled areas, inlet knots,
  the measured bed packings, the headline slice's depth and the cost model of a shot (make_chamber.py
  writes the cases from it; cost_table.py and million_segment.py read it; cases/README.md "DISAMATIC
  chamber" documents every CHOICE);
- drawing a case's walls and probe regions (plot_snapshot.py, plot_shot.py, plot_force_chains.py).

Debian's /usr/bin/python3; numpy and PyYAML only where a function needs them.
"""
import math
import os
import re
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


# ---- the sandshot executable ----

def default_bin():
    """SANDSHOT_BIN, else the release build of this tree."""
    return os.environ.get("SANDSHOT_BIN", os.path.join(ROOT, "build/release/sandshot"))


class CheckResult:
    """What `sandshot check` printed: the time-step limits (s), the chosen dt (s), the steps to the end and
    the particle count at the start."""

    LIMITS = re.compile(r"time step limits: Rayleigh (\S+) s, Hertz collision (\S+) s, travel (\S+) s, dashpot (\S+) s"
                        r" -> limit (\S+) s; dt = (\S+) s")

    def __init__(self, case, text):
        m = self.LIMITS.search(text)
        steps = re.search(r"steps to the end: (\d+)", text)
        particles = re.search(r"# particles: (\d+)", text)
        if not (m and steps and particles):
            raise RuntimeError(f"`sandshot check {case}` printed no time-step limits:\n{text}")
        self.rayleigh, self.collision, self.travel, self.dashpot, self.limit, self.dt = (float(x) for x in m.groups())
        self.steps = int(steps.group(1))
        self.particles = int(particles.group(1))
        self.text = text


def check(case, bin_=None, sets=()):
    """`sandshot check CASE [--set ...]`, parsed; a refused case raises with the engine's message."""
    bin_ = bin_ or default_bin()
    if not os.access(bin_, os.X_OK):
        raise RuntimeError(f"no sandshot executable at {bin_} (build it, or set SANDSHOT_BIN)")
    cmd = [bin_, "check", case]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"`sandshot check {case}` failed (status {out.returncode}):\n{out.stderr}")
    return CheckResult(case, out.stdout + out.stderr)


def check_text(text, bin_=None, name="case.yaml"):
    """`check` of a case given as YAML text (one that reads no files beside it)."""
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, name)
        with open(path, "w") as f:
            f.write(text)
        return check(path, bin_)


# ---- the case generators' output ----

def write_cases(files, check_only):
    """files: (path relative to the repository, text, note). Writes them; with check_only writes nothing and
    returns 1 when a file on disk differs from what the generator makes (ctest `case_generators`)."""
    differ = 0
    for rel, text, note in files:
        path = os.path.join(ROOT, rel)
        if check_only:
            try:
                with open(path) as f:
                    same = f.read() == text
            except OSError:
                same = False
            if not same:
                print(f"differs from the generator's output: {rel}")
                differ += 1
        else:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w") as f:
                f.write(text)
            print(f"wrote {rel}{note}")
    if check_only:
        print(f"{len(files) - differ} of {len(files)} files as the generator writes them")
    return 1 if differ else 0


# ---- the 5 % overlap rule of the fast presets ----

def fast_youngs_modulus(R, rho, v_max, overlap=0.05, nu=0.3, dimension=2):
    """E that keeps the largest Hertz overlap of two equal grains at `overlap` R when they meet head-on at
    v_max (undamped): delta^(5/2) = 15 m* v^2 / (16 E* sqrt(R*)). Mass as the engine's: a 2-D disc
    2 pi rho R^3, a sphere 4/3 pi rho R^3. It sizes E; the time step of the case that results is the
    engine's (`check`)."""
    m = (2 * math.pi if dimension == 2 else 4.0 / 3.0 * math.pi) * rho * R ** 3
    m_eff, R_eff, delta = m / 2, R / 2, overlap * R
    E_eff = 15 * m_eff * v_max ** 2 / (16 * math.sqrt(R_eff) * delta ** 2.5)
    return E_eff * 2 * (1 - nu ** 2)


# ---- the DISAMATIC chamber reconstruction (seed paper Section 5) ----

PHI_BED = 0.70                          # MEASURED: solid fraction of the deposited cohesive 2-D bed (the mini shot
                                        # packs at 0.68-0.70, far looser than random discs' 0.82: cohesion and
                                        # rolling resistance keep voids open; cases/README.md "DISAMATIC chamber")
# DEVIATION: the paper computes the particle rate with the hexagonal packing 0.9069 but its velocities
# v_i = A_i / (dt_i W_s) fill the area at the slot's volume rate, i.e. a stream as dense as the bed. We
# take the stream at the bed's packing, so v = A / (W_s t8) is the paper's own formula; a hexagonal
# stream also cannot be injected with the paper's noise (the slot source then delivers ~78 %).
PHI_IN = PHI_BED
PHI_BED_3D = 0.54                       # MEASURED: solid fraction of the deposited cohesive 3-D bed (the fast 2.0 bar
                                        # slice's settled bottom 0.532-0.543, the mini's 0.524-0.532; cases/README.md)
PHI_IN_3D = PHI_BED_3D                  # 3-D stream at the bed's packing, as in 2-D (the DEVIATION above)
G = 9.82
T8 = {"2.0bar": 0.74, "2.5bar": 0.65, "3.0bar": 0.64}  # Section 5.1, measured


def geometry(scale, slot_width=None, R=0.001):
    """The reconstructed chamber at `scale` (1 = the paper's size). Lengths in m, x to the right, y up.
    A scaled-down chamber may keep a wider slot (`slot_width`) so that it stays several grains wide."""
    W, H, Ws = 0.48 * scale, 0.50 * scale, slot_width or 0.04 * scale
    rib_len, rib_thick = 0.06 * scale, 0.02 * scale           # CHOICE: ribs 60 mm deep, 20 mm thick
    rib_bottoms = [0.10 * scale, 0.20 * scale, 0.30 * scale]  # CHOICE: cavities 1-3 100/80/80 mm high, cavity 4 180 mm
    neck = max(0.03 * scale, 8 * R)                           # CHOICE: slot neck above the chamber roof (inlet lives here)
    box = 0.01                                                # the paper's 10 mm x 10 mm probe boxes (not scaled)
    x0 = (W - Ws) / 2
    return dict(R=R, W=W, H=H, Ws=Ws, x0=x0, x1=x0 + Ws, rib_len=rib_len, rib_thick=rib_thick, rib_bottoms=rib_bottoms,
                neck=neck, box=box, tip=W - rib_len)


def areas(g):
    """A_1..A_4: the chamber area below the rib corners (t2, t4, t6) and the rest up to the roof (t8)."""
    W, H = g["W"], g["H"]
    levels = g["rib_bottoms"] + [H]
    rib_area = g["rib_len"] * g["rib_thick"]
    out, prev = [], 0.0
    for k, y in enumerate(levels):
        ribs_below = sum(1 for b in g["rib_bottoms"] if b + g["rib_thick"] <= y)
        ribs_before = sum(1 for b in g["rib_bottoms"] if b + g["rib_thick"] <= prev) if k else 0
        out.append(W * (y - prev) - rib_area * (ribs_below - ribs_before))
        prev = y
    return out


def knots(g, t8, phi_in=PHI_IN, phi_bed=PHI_BED):
    """Depth cancels in 3-D: the slot spans the whole slice depth (a central slice of the 0.54 m deep slot)."""
    A = areas(g)
    total = sum(A)
    v = phi_bed * total / (phi_in * g["Ws"] * t8)
    cum = [sum(A[: k + 1]) for k in range(3)]
    times = [0.0] + [t8 * c / total for c in cum]
    return times, [v] * 4, A


MILLION_N = 1.0e6         # the headline slice holds more than this many R = 1 mm spheres when full
RATE_PER_CORE = 2.6e6     # particle-steps / s / core: the 3-D fast 2.0 bar shot (cases/results/cost.md), the cost
                          # table's RATE_3D (the million segment's lattice ran at 6.2e6: a shot is dearer)


def mean_particles_of_shot(n_full, t8, end):
    """Particles averaged over a shot that fills linearly to n_full by t8 and stays full to `end`."""
    return n_full * (end - t8 / 2) / end


def core_hours(n_mean, steps, rate=RATE_PER_CORE):
    """Measured throughput x particle-steps: core-hours of a run."""
    return n_mean * steps / rate / 3600


def million_depth(R=0.001):
    """The smallest whole-mm depth with 5 % margin whose filled chamber holds more than MILLION_N spheres."""
    A = sum(areas(geometry(1.0, None, R)))
    d_min = MILLION_N * (4.0 / 3.0 * math.pi * R ** 3) / (PHI_BED_3D * A)
    return math.ceil(1.05 * d_min * 1e3) / 1e3, d_min, A


# ---- drawing a case ----

def draw_case(ax, case_file, labels):
    """Walls (black) and probe regions (red boxes) of a case, in the x-y plane."""
    import numpy as np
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
