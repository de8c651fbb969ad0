#!/usr/bin/python3
"""Writes the DISAMATIC chamber cases (seed paper Section 5) from one parametrised reconstruction.

The paper gives the chamber section (0.48 m wide, 0.50 m high), the sand slot (0.04 m, centred at the
top) and "three ribs on the fixed pattern plate (right-hand wall) forming four cavities"; it gives no
rib, cavity or vent dimensions and only t8 per pressure. Everything marked CHOICE below is our
reconstruction, documented in cases/README.md "DISAMATIC chamber"; the shared part (geometry, areas, inlet
knots, bed packings) is in sandshot_tools.py, the case files' form here. Change them and re-run:

    /usr/bin/python3 cases/tools/make_chamber.py [--bin SANDSHOT] [--check]   # rewrites cases/disamatic/*.yaml

The 3-D cases' snapshot interval and the headline slice's cost estimate need the engine's time step: the
script asks `sandshot check` (the executable of --bin) for it.

2-D: chamber_2d_*.yaml (polylines). 3-D periodic slices (Section 5.2, "a 3-D slice simulation"):
chamber_3d_fast_*.yaml (R = 2.5 mm, D = DEPTH_FAST_3D), chamber_3d_mini.yaml (the quarter-scale mini, D =
DEPTH_MINI_3D) and chamber_3d_million_*.yaml (the paper's material in a slice holding > 1e6 spheres, with a
cost estimate in its header). Walls are rectangles (polygons) spanning the depth and 2R beyond it; the slice
is a central one, so the paper's slot (0.54 of the 0.60 m depth, centred) spans all of it (`depth: [0, D]`).
3-D uses density 2100, W_pp = 0.3 (R / 1 mm)^2 (Table 3), a stream and a settled bed at 0.54 (measured; as in 2-D, the stream at the bed's packing).

Inlet knots (Section 5.3): v_i = A_i / (dt_i W_s) from the filled areas A_1..A_4 and the intervals
(t2, t4 - t2, t6 - t4, t8 - t6). The text gives only t8, so we use mass balance over the whole shot,
phi_in v W_s t8 = phi_bed A_total, and split t2, t4, t6 in proportion to the cumulative areas (a
constant volumetric rate: the only assumption that uses no unreported time). The knots are written
into each case as `speed: {times, values}` so measured t2, t4, t6 can replace them.
"""
import argparse
import math
import sys

from sandshot_tools import (G, MILLION_N, PHI_BED, PHI_BED_3D, PHI_IN, PHI_IN_3D, RATE_PER_CORE, T8, areas,
                            check_text, core_hours, default_bin, fast_youngs_modulus, geometry, knots,
                            mean_particles_of_shot, million_depth, write_cases)


def polyline(name, pts, closed=False):
    p = ", ".join(f"[{x:.5g}, {y:.5g}]" for x, y in pts)
    c = ", closed: true" if closed else ""
    return f"  - {{type: polyline, name: {name}, material: steel{c}, points: [{p}]}}\n"


def walls_2d(g):
    W, H, x0, x1, n = g["W"], g["H"], g["x0"], g["x1"], g["neck"]
    s = polyline("chamber", [(x0, H), (0, H), (0, 0), (W, 0), (W, H), (x1, H)])
    s += polyline("slot_left", [(x0, H), (x0, H + n)]) + polyline("slot_right", [(x1, H), (x1, H + n)])
    # CHOICE: the neck is capped above the inlet (the hopper's sand column): nothing leaves upwards.
    s += polyline("slot_cap", [(x0, H + n), (x1, H + n)])
    for k, b in enumerate(g["rib_bottoms"]):
        t = b + g["rib_thick"]
        s += polyline(f"rib{k + 1}", [(g["tip"], b), (W, b), (W, t), (g["tip"], t)], closed=True)
    return s


def polygon(name, a, b, z0, z1):
    """3-D: the rectangle over the x-y segment a-b spanning z0..z1."""
    v = [(a[0], a[1], z0), (b[0], b[1], z0), (b[0], b[1], z1), (a[0], a[1], z1)]
    p = ", ".join(f"[{x:.5g}, {y:.5g}, {z:.5g}]" for x, y, z in v)
    return f"  - {{type: polygon, name: {name}, material: steel, vertices: [{p}]}}\n"


def walls_3d(g, z0, z1):
    """The 2-D walls as rectangles spanning the slice depth (z0..z1 reach 2R beyond the periodic range, so a
    particle near the seam never meets a polygon edge)."""
    W, H, x0, x1, n = g["W"], g["H"], g["x0"], g["x1"], g["neck"]
    s = polygon("chamber_left", (0, 0), (0, H), z0, z1) + polygon("chamber_right", (W, 0), (W, H), z0, z1)
    s += polygon("chamber_floor", (0, 0), (W, 0), z0, z1)
    s += polygon("roof_left", (0, H), (x0, H), z0, z1) + polygon("roof_right", (x1, H), (W, H), z0, z1)
    s += polygon("slot_left", (x0, H), (x0, H + n), z0, z1) + polygon("slot_right", (x1, H), (x1, H + n), z0, z1)
    s += polygon("slot_cap", (x0, H + n), (x1, H + n), z0, z1)   # as in 2-D: the neck is capped above the inlet
    for k, b in enumerate(g["rib_bottoms"]):
        t = b + g["rib_thick"]
        s += polygon(f"rib{k + 1}_bottom", (g["tip"], b), (W, b), z0, z1)
        s += polygon(f"rib{k + 1}_tip", (g["tip"], b), (g["tip"], t), z0, z1)
        s += polygon(f"rib{k + 1}_top", (g["tip"], t), (W, t), z0, z1)
    return s


def regions(g):
    """Probe regions: cavities (t1, t3, t5, t7), 10 x 10 mm corner boxes in each cavity under its rib's
    tip (t2, t4, t6), the top band (t8) and the whole chamber."""
    W, H, tip, box = g["W"], g["H"], g["tip"], g["box"]
    bottoms, th = g["rib_bottoms"], g["rib_thick"]
    r = {}
    lows = [0.0] + [b + th for b in bottoms]
    highs = bottoms + [H]
    for k in range(4):
        r[f"cavity{k + 1}"] = ([tip, lows[k]], [W, highs[k]])
    for k, b in enumerate(bottoms):
        # Inside cavity k, under the rib's tip: the sand must be in the cavity before it can reach the
        # corner, so t1 <= t2, t3 <= t4, t5 <= t6 hold by construction (the paper's Fig. 13 boxes).
        r[f"corner{k + 1}"] = ([tip, b - box], [tip + box, b])
    band = max(0.04 * H, 6 * g["R"])  # CHOICE: t8 = this band under the roof (20 mm at full scale) 80 % full
    r["top_band"] = ([0.0, H - band], [W, H])
    r["chamber"] = ([0.0, 0.0], [W, H])
    return r


def vec(v):
    return "[" + ", ".join(f"{x:.5g}" for x in v) + "]"


def case_text(name, title, scale, R, E, W_pp, mu_s, t8, pressure, end, extra_comment, collision_steps=20,
              v_max=None, thermo_every=5000, snapshot_every=0, seed=7, slot_width=None, phi_in=PHI_IN, front_bin=None,
              depth=None, checkpoint_minutes=0, side_walls=False):
    """depth None: the 2-D section; depth D: the 3-D slice z = 0..D, periodic in z (density 2100, PHI_BED_3D),
    or with side_walls bounded by frictionless planes at z = 0 and z = D (material side_steel, interaction 2)."""
    three = depth is not None
    phi_bed = PHI_BED_3D if three else PHI_BED
    g = geometry(scale, slot_width, R)
    times, values, A = knots(g, t8, phi_in, phi_bed)
    rho = 2100.0 if three else 1720.0
    if v_max is None:
        v_max = max(values) + math.sqrt(2 * G * g["H"]) + 1.0
    reg = regions(g)
    lines = []
    lines.append(f"# {title}\n")
    lines.append("# Generated by cases/tools/make_chamber.py (edit that, not this file). The chamber is a RECONSTRUCTION:\n")
    lines.append("# the paper (seed, Section 5.2) gives 0.48 x 0.50 m, a 0.04 m slot centred at the top and three ribs on\n")
    lines.append("# the right-hand wall forming four cavities, but no rib, cavity or vent dimensions (cases/README.md).\n")
    lines.append(f"# Scale {scale:g} of the paper's chamber: W = {g['W']:.4g} m, H = {g['H']:.4g} m, slot {g['Ws']:.4g} m at "
                 f"x = {g['x0']:.4g}..{g['x1']:.4g}; ribs {g['rib_len']:.4g} m deep, {g['rib_thick']:.4g} m thick, bottoms at "
                 f"{', '.join(f'{b:.4g}' for b in g['rib_bottoms'])} m.\n")
    lines.append(f"# Inlet ({pressure}): mass balance phi_in v W_s t8 = phi_bed A with t8 = {t8:.4g} s, phi_in = {phi_in:.4f}, "
                 f"phi_bed = {phi_bed}, areas A1..A4 = {', '.join(f'{a:.5g}' for a in A)} m^2 -> v = {values[0]:.4g} m/s.\n")
    for c in extra_comment:
        lines.append(f"# {c}\n")
    if three:
        if side_walls:
            lines.append(f"# 3-D slice: depth D = {depth:.4g} m = {depth / (2 * R):.3g} diameters between frictionless front and back walls (planes at\n")
            lines.append("# z = 0 and z = D, material side_steel, interaction 2: their friction is a parameter). Walls: rectangles spanning z = -2R..D + 2R.\n")
        else:
            lines.append(f"# 3-D slice: depth D = {depth:.4g} m = {depth / (2 * R):.3g} diameters, periodic in z, a central slice of the 0.60 m deep\n")
            lines.append("# chamber; the paper's slot (0.54 m deep, centred) spans all of it. Walls: rectangles spanning z = -2R..D + 2R.\n")
        n_full = phi_bed * sum(A) * depth / (4.0 / 3.0 * math.pi * R ** 3)
        lines.append(f"# Filled chamber: phi_bed A D / (4/3 pi R^3) = {n_full:.4g} spheres.\n")
        lines.append("dimension: 3\n")
        lines.append(f"domain: {{lo: [{-0.01 * scale:.4g}, {-0.01 * scale:.4g}, 0], hi: [{g['W'] + 0.01 * scale:.4g}, "
                     f"{g['H'] + g['neck'] + 0.01 * scale:.4g}, {depth:.5g}], periodic: [false, false, {'false' if side_walls else 'true'}]}}\n")
    else:
        lines.append("dimension: 2\n")
        lines.append(f"domain: {{lo: [{-0.01 * scale:.4g}, {-0.01 * scale:.4g}], hi: [{g['W'] + 0.01 * scale:.4g}, {g['H'] + g['neck'] + 0.01 * scale:.4g}]}}\n")
    lines.append(f"time: {{end: {end:.4g}, dt: auto, max_impact_speed: {v_max:.3g}, collision_steps: {collision_steps}}}\n")
    lines.append("gravity: [0, -9.82, 0]\n" if three else "gravity: [0, -9.82]\n")
    lines.append(f"seed: {seed}\n")
    lines.append("materials:\n")
    lines.append(f"  sand: {{youngs_modulus: {E:.4g}, poisson_ratio: 0.3, density: {rho:g}}}\n")
    lines.append("  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}\n")
    if side_walls:
        lines.append("  side_steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}\n")
    lines.append("contact: {limit_force: repulsive, tension: clipped}\n")
    lines.append("interactions:\n")
    lines.append(f"  - {{materials: [sand, sand], restitution: 0.01, friction: {mu_s:g}, rolling_friction: 0.3, cohesion_energy: {W_pp:.4g}}}\n")
    lines.append("  - {materials: [sand, steel], restitution: 0.01, friction: 0.35}\n")
    if side_walls:
        lines.append("  - {materials: [sand, side_steel], restitution: 0.01, friction: 0}\n")
    lines.append("walls:\n")
    lines.append(walls_3d(g, -2 * R, depth + 2 * R) if three else walls_2d(g))
    if side_walls:
        lines.append("  - {type: plane, name: front_wall, material: side_steel, point: [0, 0, 0], normal: [0, 0, 1]}\n")
        lines.append(f"  - {{type: plane, name: back_wall, material: side_steel, point: [0, 0, {depth:.5g}], normal: [0, 0, -1]}}\n")
    # CHOICE: the rows enter at the roof, just inside the chamber: with the paper's +-1 m/s horizontal noise,
    # rows started up in the neck hit its walls and block the next rows (the inlet then falls ~30 % short).
    y_in = g["H"] - 1.1 * R
    lines.append("sources:\n")
    lines.append("  - type: slot\n    name: shot\n    material: sand\n")
    lines.append(f"    radius: {R:.4g}\n")
    # The slot's edges: the source computes the rate from |to - from| = W_s and keeps its rows R inside.
    lines.append(f"    from: [{g['x0']:.5g}, {y_in:.5g}]\n    to: [{g['x1']:.5g}, {y_in:.5g}]\n")
    if three:
        lines.append(f"    depth: [0, {depth:.5g}]\n")
    lines.append("    direction: [0, -1, 0]\n" if three else "    direction: [0, -1]\n")
    lines.append(f"    speed: {{times: {vec(times)}, values: {vec(values)}}}\n")
    lines.append(f"    packing_fraction: {phi_in:.4f}\n")
    lines.append("    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}\n")
    lines.append(f"    end: {end:.4g}\n    seed: {seed}\n")
    lines.append("probes:\n  regions:\n")
    for k, (lo, hi) in reg.items():
        lines.append(f"    {k}: {{lo: {vec(lo)}, hi: {vec(hi)}}}\n")
    lines.append("  filling:\n")
    lines.append(f"    sample_every: {max(0.005, end / 200):.3g}\n    packing_reference: {phi_bed}\n    robust_fraction: 0.10\n")
    lines.append("    events:\n")
    ev = [("t1", "cavity1"), ("t2", "corner1"), ("t3", "cavity2"), ("t4", "corner2"), ("t5", "cavity3"),
          ("t6", "corner3"), ("t7", "cavity4")]
    for e, r in ev:
        lines.append(f"      {e}: {{region: {r}}}\n")
    # CHOICE: t8 = the chamber 90 % full (fill fraction of the whole chamber at the bed's packing). Without
    # the air's compaction the last corners under the roof stay open (the shot stops when the heap under the
    # slot reaches the roof), so a band under the roof never fills; the global fraction is robust.
    lines.append("      t8: {region: chamber, fill_fraction: 0.9}\n")
    lines.append("  flow_front:\n    at: [t2, t4, t6]\n")
    # Columns left of the rib tips only: a column through a rib reports the front under the rib.
    lines.append(f"    x_range: [0.0, {g['tip']:.4g}]\n    bin_width: {front_bin or max(0.02 * scale, 4 * R):.4g}\n"
                 f"    cell_height: {max(0.01 * scale, 2.5 * R):.4g}\n    solid_fraction: 0.3\n    floor: 0.0\n")
    # CHOICE: the deposit is the grains slower than half the inlet speed. The stream enters as dense as the bed
    # and only speeds up as it falls (the noise along it is at most 0.2 m/s), so by solid fraction alone the
    # column under the slot reads full to the roof; a grain this slow has been stopped by the sand below it.
    lines.append(f"    max_speed: {0.5 * min(values):.3g}\n")
    lines.append("stop:\n  after_event: {event: t8, delay: 0.02}\n")
    lines.append(f"neighbor: {{max_radius: {R:.4g}}}\n")
    lines.append(f"output: {{thermo_every: {thermo_every}, final_state: true")
    if snapshot_every:
        lines.append(f", snapshot_every: {snapshot_every}")
    if checkpoint_minutes:
        lines.append(f", checkpoint_wall_minutes: {checkpoint_minutes:g}, keep_checkpoints: 3")
    lines.append("}\n")
    return "".join(lines)


# 3-D periodic slices (seed paper Section 5.2: "a 3-D slice simulation ... applying a periodic boundary in the
# z-direction"). The slice depths are parameters; each is at least 5 diameters.
DEPTH_FAST_3D = 0.025     # m: fast preset, R = 2.5 mm -> 5 diameters
DEPTH_MINI_3D = 0.020     # m: quarter-scale mini, R = 2 mm -> 5 diameters
MILLION_CKPT_MIN = 30     # checkpoint every this many wall-clock minutes
W3D = 0.3                 # Table 3, 3-D cohesion at R = 1 mm


def cases_3d(bin_):
    written = []
    R_paper = 0.001
    for p, t8 in T8.items():
        # Fast 3-D preset: R = 2.5 mm as the 2-D fast; E by the 5 % overlap rule for spheres; W_pp = 0.3 (R / 1 mm)^2.
        R, D = 0.0025, DEPTH_FAST_3D
        g = geometry(1.0, None, R)
        v = knots(g, t8, PHI_IN_3D, PHI_BED_3D)[1][0]
        v_max = v + math.sqrt(2 * G * g["H"]) + 1.0
        E = fast_youngs_modulus(R, 2100.0, v_max, dimension=3)
        W = W3D * (R / R_paper) ** 2

        def fast_3d(snapshot_every):
            return case_text(f"chamber_3d_fast_{p}", f"DISAMATIC sand shot, 3-D periodic slice, {p}, FAST preset (R = 2.5 mm, E = {E:.3g} Pa, D = {D * 1e3:g} mm)",
                             1.0, R, float(f"{E:.3g}"), W, 0.5, t8, p, t8 + 0.15,
                             [f"FAST: E sized for a 5 % sphere-sphere overlap at v_max = {v_max:.3g} m/s (inlet + free fall over H + 1 m/s noise);",
                              f"W_pp = 0.3 (R / 1 mm)^2 = {W:.4g} J/m^2 (Table 3's 3-D W at the paper's R, Bond-number scaling); density 2100 (Table 2, 3-D)."],
                             v_max=v_max, thermo_every=20000, depth=D, phi_in=PHI_IN_3D, snapshot_every=snapshot_every)
        # Snapshots every ~0.01 s, for the flow pictures at t2, t4, t6 (plot_shot.py takes the nearest), at the
        # engine's time step (`sandshot check` of the case; the snapshots do not change it).
        txt = fast_3d(round(0.01 / check_text(fast_3d(0), bin_).dt))
        written.append((f"chamber_3d_fast_{p}.yaml", txt))
        # Headline: the paper's material (Tables 2-3, R = 1 mm, E = 17 GPa) in a slice deep enough for > 1e6 spheres.
        R = R_paper
        D, d_min, A = million_depth(R)
        g = geometry(1.0, None, R)
        v = knots(g, t8, PHI_IN_3D, PHI_BED_3D)[1][0]
        v_max = v + math.sqrt(2 * G * g["H"]) + 1.0
        end = t8 + 0.15
        n_full = PHI_BED_3D * A * D / (4.0 / 3.0 * math.pi * R ** 3)
        n_avg = mean_particles_of_shot(n_full, t8, end)

        def million(dt):
            steps = end / dt
            core_h = core_hours(n_avg, steps)
            return case_text(f"chamber_3d_million_{p}", f"DISAMATIC sand shot, 3-D periodic slice, {p}, HEADLINE (paper material, > 1e6 spheres)",
                             1.0, R, 1.7e10, W3D, 0.5, t8, p, end,
                             [f"HEADLINE jobscript case: Tables 2-3 (R = 1 mm, E = 17 GPa, W_pp = 0.3, density 2100). Depth: N > {MILLION_N:.0e} needs",
                              f"D > N (4/3 pi R^3) / (phi_bed A) = {d_min * 1e3:.2f} mm (A = {A:.4g} m^2, phi_bed = {PHI_BED_3D}); D = {D * 1e3:g} mm (5 % margin,",
                              f"whole mm) holds {n_full:.4g} spheres when full.",
                              "COST ESTIMATE: core-hours = N_avg * (t_end / dt) / (r * 3600), N_avg = N_full (t_end - t8 / 2) / t_end (linear filling",
                              f"to t8, then full), r = particle-steps / s / core ({RATE_PER_CORE:.2g} measured on the 3-D fast 2.0 bar shot, cases/README.md; the",
                              f"dilute jet is cheaper, load imbalance dearer). Here: N_full = {n_full:.4g}, t_end = {end:.3g} s, dt ~ {dt:.3g} s",
                              f"(`sandshot check` prints the engine's), {steps:.3g} steps, N_avg = {n_avg:.3g} -> ~{core_h:.0f} core-hours",
                              f"(~{core_h / 64:.0f} h on 64 cores at perfect scaling). Memory: ~0.6-0.9 kB per particle (bench/README.md, 2M bed).",
                              f"Checkpoints every {MILLION_CKPT_MIN} wall-clock minutes (keep 3); run it as a restart chain, e.g.",
                              f"jobscripts/slurm_restart_chain.sh --case cases/disamatic/chamber_3d_million_{p}.yaml --jobs 4 --nodes 1",
                              "--ranks-per-node 64 --time 24:00:00 --out OUT (jobscripts/README.md); each job resumes with --restart latest."],
                             v_max=v_max, thermo_every=20000, depth=D, checkpoint_minutes=MILLION_CKPT_MIN, phi_in=PHI_IN_3D)
        # The header quotes the engine's dt (`sandshot check` of the case; the header does not change it).
        txt = million(check_text(million(1.0), bin_).dt)
        written.append((f"chamber_3d_million_{p}.yaml", txt))
    # Quarter-scale mini (the 2-D mini's slice): R = 2 mm, 20 mm slot, 3 m/s inlet.
    R, scale, v_in, slot, D = 0.002, 0.25, 3.0, 0.024, DEPTH_MINI_3D
    g = geometry(scale, slot, R)
    A = sum(areas(g))
    t8_mini = PHI_BED_3D * A / (PHI_IN_3D * g["Ws"] * v_in)
    v_max = v_in + math.sqrt(2 * G * g["H"]) + 1.0
    E = fast_youngs_modulus(R, 2100.0, v_max, dimension=3)
    W = W3D * (R / R_paper) ** 2
    txt = case_text("chamber_3d_mini", f"Quarter-scale DISAMATIC chamber with a 24 mm slot, 3-D periodic slice D = {D * 1e3:g} mm (the 2-D mini's slice)",
                    scale, R, float(f"{E:.3g}"), W, 0.5, t8_mini, f"{v_in} m/s inlet", t8_mini + 0.12,
                    [f"A study variant, not a paper preset: quarter scale, R = 2 mm, inlet {v_in} m/s (t8 by mass balance {t8_mini:.3f} s),",
                     f"E = {E:.3g} Pa for a 5 % sphere overlap at {v_max:.3g} m/s, W_pp = 0.3 (R / 1 mm)^2 = {W:.3g} J/m^2 (Bond-number scaling)."],
                    v_max=v_max, thermo_every=20000, seed=3, slot_width=slot, depth=D, phi_in=PHI_IN_3D)
    written.append(("chamber_3d_mini.yaml", txt))
    # The diagnosis's 3-D test bed: the mini between frictionless front and back walls, so that their
    # friction is an effect that grows from 0 (periodic depth is not the limit of any wall friction), and
    # the shot cut at 0.17 s: t1..t6 and the fronts (t6 ~ 0.14 s, margin for effects that delay it) at a
    # sixth of the whole shot's cost (the heap reaches the roof ~0.16 s and the slot jams, t7 and t8 then
    # say more about the jam than about the flow).
    bed_end = 0.17
    txt = case_text("chamber_3d_bed", f"The diagnosis's 3-D test bed: the 3-D mini between frictionless front and back walls, cut at {bed_end:g} s",
                    scale, R, float(f"{E:.3g}"), W, 0.5, t8_mini, f"{v_in} m/s inlet", bed_end,
                    [f"A study variant, not a paper preset: chamber_3d_mini.yaml (quarter scale, R = 2 mm, inlet {v_in} m/s, E = {E:.3g} Pa,",
                     f"W_pp = {W:.3g} J/m^2) with walls at z = 0 and z = D and the shot cut at {bed_end:g} s (t1..t6 and the fronts; cases/README.md \"Diagnosis\")."],
                    v_max=v_max, thermo_every=20000, seed=3, slot_width=slot, depth=D, phi_in=PHI_IN_3D, side_walls=True)
    written.append(("chamber_3d_bed.yaml", txt))
    return written


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=default_bin(), help="sandshot executable whose `check` gives the 3-D cases' time "
                    "steps (default: $SANDSHOT_BIN, else build/release/sandshot)")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a case file differs from this output")
    a = ap.parse_args()
    R_paper, E_paper, W2d = 0.001, 1.7e10, 0.5
    written = []
    for p, t8 in T8.items():
        # Paper preset: Tables 2-3 (R = 1 mm, E = 17 GPa); the time step from the engine's limits.
        txt = case_text(f"chamber_2d_{p}", f"DISAMATIC sand shot, 2-D, {p}, PAPER preset (Tables 2-3: R = 1 mm, E = 17 GPa)",
                        1.0, R_paper, E_paper, W2d, 0.5, t8, p, t8 + 0.15,
                        ["Expensive: ~60k discs and ~2M steps (cost table in cases/README.md); run it as a jobscript."])
        written.append((f"chamber_2d_{p}.yaml", txt))
        # Fast preset: coarser discs (R = 2.5 mm) and a reduced E bounded by the 5 % overlap rule; cohesion
        # scaled to keep the granular Bond number (pull-off / weight ~ W R / R^3): W = 0.5 (R / 1 mm)^2.
        R = 0.0025
        g = geometry(1.0, None, R)
        v = knots(g, t8)[1][0]
        v_max = v + math.sqrt(2 * G * g["H"]) + 1.0
        E = fast_youngs_modulus(R, 1720.0, v_max)
        txt = case_text(f"chamber_2d_fast_{p}", f"DISAMATIC sand shot, 2-D, {p}, FAST preset (R = 2.5 mm, E = {E:.3g} Pa)", 1.0, R,
                        float(f"{E:.3g}"), W2d * (R / R_paper) ** 2, 0.5, t8, p, t8 + 0.15,
                        [f"FAST: E sized for a 5 % overlap at v_max = {v_max:.3g} m/s (inlet + free fall over H + 1 m/s noise);",
                         f"W_pp = 0.5 (R / 1 mm)^2 = {W2d * (R / R_paper) ** 2:.4g} J/m^2 keeps the Bond number of the paper's grains."],
                        # Snapshots every ~0.01 s (dt 0.68-0.75 us, `sandshot check`),
                        # for the flow pictures at t2, t4, t6 (plot_shot.py takes the nearest).
                        v_max=v_max, thermo_every=20000, snapshot_every=13000)
        written.append((f"chamber_2d_fast_{p}.yaml", txt))
    # The quarter-scale study case (CI tests and the diagnosis study): 0.12 x 0.125 m, R = 2 mm, a slow
    # inlet (3 m/s), so one shot is ~10 s of one core.
    # Slots only 5-6 grains wide hold ~4-5 grains per hexagonal row: a stream at 0.70 exceeds what rows
    # with the +-1 m/s noise can take (the source reported ~37 % deficit), so the small cases use a
    # 0.55 stream (CHOICE), well inside the capacity.
    R, scale, v_in, slot, phi_small = 0.002, 0.25, 3.0, 0.024, 0.55
    g = geometry(scale, slot, R)
    A = sum(areas(g))
    t8_mini = PHI_BED * A / (phi_small * g["Ws"] * v_in)
    v_max = v_in + math.sqrt(2 * G * g["H"]) + 1.0
    E = fast_youngs_modulus(R, 1720.0, v_max)
    txt = case_text("chamber_2d_mini", "Quarter-scale DISAMATIC chamber with a 24 mm slot, 2-D (CI tests and the diagnosis study)", scale, R,
                    float(f"{E:.3g}"), W2d * (R / R_paper) ** 2, 0.5, t8_mini, f"{v_in} m/s inlet", t8_mini + 0.12,
                    [f"A study variant, not a paper preset: quarter scale, 24 mm slot, 35 mm front columns (3), R = 2 mm, a 0.55 stream at {v_in} m/s (t8 by mass balance {t8_mini:.3f} s),",
                     f"E = {E:.3g} Pa for a 5 % overlap at {v_max:.3g} m/s, W_pp = 0.5 (R / 1 mm)^2 (Bond-number scaling)."],
                    v_max=v_max, thermo_every=20000, seed=3, slot_width=slot, phi_in=phi_small, front_bin=0.035)
    written.append(("chamber_2d_mini.yaml", txt))
    # The half-scale 2.0 bar shot (the README's default case): 0.24 x 0.25 m, R = 3 mm and a 30 mm slot
    # (5 grains wide; the geometric half would be 20 mm, too narrow for the coarse grains), the 2.0 bar
    # inlet speed; t8 by mass balance 0.25 s. ~1,300 discs when full, a few minutes on 2 cores (R = 2 mm
    # with a 20 mm slot took over 10 minutes).
    R, scale, slot = 0.003, 0.5, 0.03
    g = geometry(scale, slot, R)
    v2 = knots(geometry(1.0), T8["2.0bar"])[1][0]
    A = sum(areas(g))
    t8_half = PHI_BED * A / (phi_small * g["Ws"] * v2)
    v_max = v2 + math.sqrt(2 * G * g["H"]) + 1.0
    E = fast_youngs_modulus(R, 1720.0, v_max)
    half_comment = [f"Half scale with a 30 mm slot, R = 3 mm, the 2.0 bar inlet speed {v2:.3g} m/s: t8 by mass balance {t8_half:.3f} s;",
                    f"E = {E:.3g} Pa for a 5 % overlap at {v_max:.3g} m/s; W_pp = 0.5 (R / 1 mm)^2."]
    txt = case_text("chamber_2d_half_2.0bar", "Half-scale DISAMATIC sand shot, 2-D, 2.0 bar inlet speed, FAST preset", scale, R,
                    float(f"{E:.3g}"), W2d * (R / R_paper) ** 2, 0.5, t8_half, "2.0 bar speed, half scale", t8_half + 0.1,
                    half_comment, v_max=v_max, thermo_every=20000, seed=5, slot_width=slot, phi_in=phi_small)
    written.append(("chamber_2d_half_2.0bar.yaml", txt))
    steps_per_snapshot = 10000  # ~0.01 s at this case's dt
    default = case_text("default", "The README's default case: a small fast 2-D DISAMATIC shot (half-scale chamber, 2.0 bar inlet speed)",
                        scale, R, float(f"{E:.3g}"), W2d * (R / R_paper) ** 2, 0.5, t8_half, "2.0 bar speed, half scale",
                        t8_half + 0.1, half_comment + ["Same as cases/disamatic/chamber_2d_half_2.0bar.yaml, with snapshots for the flow pictures."],
                        v_max=v_max, thermo_every=20000, seed=5, slot_width=slot, snapshot_every=steps_per_snapshot,
                        phi_in=phi_small)
    written += cases_3d(a.bin)
    files = [("cases/default.yaml", default, "")] + [(f"cases/disamatic/{fname}", txt, "") for fname, txt in written]
    status = write_cases(files, a.check)
    if not a.check:
        print("knots (constant-rate split), 2-D full scale:")
        for p, t8 in T8.items():
            times, values, A = knots(geometry(1.0), t8)
            print(f"  {p}: t8 = {t8} s, t2/t4/t6 = {', '.join(f'{t:.3f}' for t in times[1:])} s, v = {values[0]:.3f} m/s")
    return status


if __name__ == "__main__":
    sys.exit(main())
