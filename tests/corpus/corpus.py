#!/usr/bin/python3
"""A generated corpus of malformed inputs for `sandshot`: case files, STL meshes, LAMMPS data files,
observation files, effect catalogues, checkpoints and command lines. Each input is run once (30 s
limit) and must end with a non-zero status and one error that names the file, the key or line, and
the reason; never a crash, a sanitizer report, a hang, or an allocation beyond the limit.

    corpus.py --bin build/debug/sandshot --work DIR [--subset ci] [--list]

Under an AddressSanitizer build (the debug preset) the run sets max_allocation_size_mb and
hard_rss_limit_mb, so that an unbounded allocation is a crash; otherwise the address space is capped
(RLIMIT_AS). Prints one line per failing input and the tally; exit status 0 when all pass.
"""
import argparse
import json
import os
import re
import shutil
import stat
import struct
import subprocess
import sys
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
LIMIT_S = 30
ALLOC_MB = 2048

CRASH = re.compile(r"AddressSanitizer|LeakSanitizer|runtime error:|Segmentation fault|signal 11|core dumped|"
                   r"terminate called|std::bad_alloc|Aborted|stack-overflow|MPI_ABORT was invoked")

# ---- the valid inputs the mutations start from ------------------------------------------------------

CASE_2D = """dimension: 2
domain: {lo: [0, 0], hi: [0.04, 0.04]}
time: {steps: 20, dt: auto}
gravity: [0, -9.81]
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5, rolling_friction: 0.2, cohesion_energy: 0.05}
  - {materials: [sand, steel], restitution: 0.3, friction: 0.4}
walls:
  - {type: box, name: container, lo: [0, 0], hi: [0.04, 0.04], inside: true, material: steel}
particles:
  - {type: lattice, material: sand, radius: 0.0005, region: {lo: [0.005, 0.005], hi: [0.02, 0.02]}, spacing: 0.0011, seed: 3}
output: {thermo_every: 10, final_state: false}
"""

CASE_STL = """dimension: 3
domain: {lo: [0, 0, 0], hi: [0.1, 0.1, 0.1]}
time: {steps: 10, dt: auto}
materials: {a: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1000}}
interactions: [{materials: [a, a], restitution: 0.5, friction: 0.5}]
walls: [{type: stl, file: MESH, material: a}]
particles: [{type: list, material: a, radius: 0.005, positions: [[0.05, 0.05, 0.05]]}]
output: {thermo_every: 10, final_state: false}
"""

CASE_DATA = """dimension: 3
domain: {lo: [0, 0, 0], hi: [0.01, 0.01, 0.01]}
time: {steps: 10, dt: auto}
materials: {a: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1000}}
interactions: [{materials: [a, a], restitution: 0.5, friction: 0.5}]
particles: [{type: lammps_data, material: a, file: DATA}]
neighbor: {max_radius: 0.0005, min_radius: 0.0001}
output: {thermo_every: 10, final_state: false}
"""

STL_OK = """solid floor
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 0.1 0 0
      vertex 0 0.1 0
    endloop
  endfacet
endsolid floor
"""

DATA_HEAD = """LAMMPS data file

2 atoms
1 atom types
0 0.01 xlo xhi
0 0.01 ylo yhi
0 0.01 zlo zhi

Atoms # sphere

"""
DATA_ATOMS = "1 1 0.0005 1000 0.002 0.002 0.002\n2 1 0.0005 1000 0.006 0.006 0.006\n"

OBS_OK = {"format": "sandshot-observations/1",
          "observables": {"kinetic_energy": {"value": 0.001, "unit": "J", "uncertainty": 0.0001}}}

CAT_OK = {"format": "sandshot-effects/1", "seed_keys": ["particles.0.seed"],
          "effects": {"friction": {"set": ["interactions.0.friction={value}"],
                                   "parameter": {"name": "mu", "unit": "1", "prior": [0.2, 0.8], "baseline": 0.5}}}}


class Corpus:
    def __init__(self, work):
        self.work = work
        self.dir = os.path.join(work, "inputs")
        self.cases = []  # dicts: name, kind, args (list), expect (regexes), ci (bool)

    def path(self, name):
        return os.path.join(self.dir, name)

    def write(self, name, data):
        p = self.path(name)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        with open(p, "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
        return p

    def add(self, name, kind, args, expect, ci=False, valid=False):
        # valid: an extreme but legal input, which must run to its end (status 0) without a crash
        self.cases.append({"name": name, "kind": kind, "args": args, "expect": expect, "ci": ci, "valid": valid})


def set_key(tree, dotted, value):
    """Sets a dotted key path (list indices as numbers) in a parsed YAML tree; value None deletes."""
    parts = dotted.split(".")
    cur = tree
    for p in parts[:-1]:
        cur = cur[int(p)] if isinstance(cur, list) else cur.setdefault(p, {})
    last = parts[-1]
    if isinstance(cur, list):
        cur[int(last)] = value
    elif value is None:
        cur.pop(last, None)
    else:
        cur[last] = value


def dump(tree):
    return yaml.safe_dump(tree, default_flow_style=None, sort_keys=False)


def line_key(name, key):
    """The config error of a YAML key: FILE: key 'KEY' (line N): ..."""
    return re.escape(name) + r": key '" + re.escape(key) + r"'( \(line \d+\))?: "


# ---- case files ---------------------------------------------------------------------------------------

def case_files(c):
    base = yaml.safe_load(CASE_2D)
    mutations = [
        # key, value, reason (regex), in CI
        ("time.steps", -5, "must be a positive integer", True),
        ("time.steps", 1.5, "expected an integer", False),
        ("time.steps", "many", "expected an integer", False),
        ("time.steps", 1e30, "expected an integer", False),
        ("time.dt", 0, "must be positive", False),
        ("time.dt", 1.0, "exceeds the stability limit", True),
        ("time.dt", "fast", "expected 'auto' or a number", False),
        ("time.dt_fraction", 2, r"must be in \(0, 1\]", False),
        ("time.collision_steps", -1, "must be positive", False),
        ("dimension", 4, "", False),
        ("dimension", "two", "", False),
        ("domain.lo", [0], "expected 2 or 3 numbers", False),
        ("domain.hi", [0, 0], "", True),
        ("domain.hi", ["a", 1], "expected a number", False),
        ("domain.lo", [float("nan"), 0], "expected a (finite )?number", True),
        ("domain.periodic", [True, "maybe"], "expected true or false", False),
        ("gravity", [0, "g"], "expected a number", False),
        ("gravity", 9.81, "expected a vector", False),
        ("materials.sand.youngs_modulus", -1.0, "must be positive", False),
        ("materials.sand.youngs_modulus", float("inf"), "expected a (finite )?number", True),
        ("materials.sand.poisson_ratio", 0.7, r"\(-1, 0.5\)", False),
        ("materials.sand.density", 0, "must be positive", False),
        ("materials.sand.densty", 2500, "unknown key", True),
        ("materials", {}, "", False),
        ("interactions.0.restitution", 1.5, "", False),
        ("interactions.0.restitution", -0.1, "", False),
        ("interactions.0.friction", -1, "", False),
        ("interactions.0.materials", ["sand", "clay"], "clay", True),
        ("interactions.0.cohesion_energy", -1, "", False),
        ("interactions.0.rolling_friction", "x", "expected a number", False),
        ("interactions", [], "no interaction for the pair", False),
        ("walls.0.type", "sphere", "unknown value 'sphere'", False),
        ("walls.0.hi", [0, 0], "", False),
        ("walls.0.material", "wood", "wood", False),
        ("walls.0.velocity", [1, "x"], "expected a number", False),
        ("particles.0.type", "cloud", "unknown value 'cloud'", False),
        ("particles.0.radius", 0, "must be positive", False),
        ("particles.0.radius", -1e-3, "must be positive", False),
        ("particles.0.radius", 1e300, "", False),
        ("particles.0.spacing", 0.0005, "must be at least the diameter", False),
        ("particles.0.region.hi", [0.05, 0.02], "outside the domain", True),
        ("particles.0.region", "everywhere", "expected a map", False),
        ("particles.0.material", "clay", "clay", False),
        ("particles.0.seed", -3, "must not be negative", False),
        ("output.checkpoint_every", -5, "must not be negative", False),
        ("output.keep_checkpoints", 0, "must be a positive integer", False),
        ("output.thermo_every", "often", "expected an integer", False),
        ("stop.max_overlap", 0, "must be positive", True),
        ("stop.max_overlap", -1, "must be positive", False),
        ("neighbor.skin", -1, "", False),
        ("balance.method", "magic", "unknown value 'magic'", False),
        ("balance.check_every", 0, "must be a positive integer", False),
        ("deterministic", "maybe", "expected true or false", False),
        ("seed", -1, "", False),
        ("tiem", {"steps": 3}, "unknown key", False),
    ]
    for k, (key, value, reason, ci) in enumerate(mutations):
        tree = yaml.safe_load(CASE_2D)
        set_key(tree, key, value)
        name = f"case/m{k:02d}_{key.replace('.', '_')}.yaml"
        p = c.write(name, dump(tree))
        top = key.split(".")[0]
        c.add(name, "case", ["check", p], [re.escape(os.path.basename(p)) + r": key '" + re.escape(top), reason], ci)
    # Whole-file damage and extreme values
    raw = [
        ("case/empty.yaml", "", r"empty\.yaml: ", "", False),
        ("case/syntax.yaml", CASE_2D.replace("hi: [0.04, 0.04]}", "hi: [0.04, 0.04}"), r"syntax\.yaml \(line \d+\): YAML syntax error", "", True),
        ("case/list.yaml", "- 1\n- 2\n", r"list\.yaml: ", "", False),
        ("case/binary.yaml", bytes(range(256)) * 8, r"binary\.yaml", "", False),
        ("case/deep.yaml", "time: " + "[" * 20000 + "]" * 20000 + "\n", r"deep\.yaml", "", True),
        ("case/long_string.yaml", CASE_2D.replace("name: container", "name: " + "x" * 2_000_000) + "tiem: 1\n", r"long_string\.yaml: key 'tiem'", "unknown key", False),
        ("case/dup_key.yaml", CASE_2D + "dimension: 3\n", r"dup_key\.yaml", "", False),
        ("case/tab.yaml", CASE_2D.replace("dimension: 2", "dimension:\t2\n\t"), r"tab\.yaml", "", False),
    ]
    for name, text, where, reason, ci in raw:
        p = c.write(name, text)
        c.add(name, "case", ["check", p], [where, reason], ci)
    # Numbers the engine must refuse: an end needing more steps than a run can count, a fill that can
    # never be placed, a huge domain (cell grid), a huge radius with a huge domain.
    extreme = [
        ("case/end_1e300.yaml", {"time": {"end": 1e300, "dt": "auto"}}, "time.end", "more than a run can count", True),
        ("case/fill_1e18.yaml", {"particles": [{"type": "random_fill", "material": "sand", "radius": 0.0005,
                                                 "region": {"lo": [0.005, 0.005], "hi": [0.02, 0.02]}, "count": 10**18, "seed": 1}]},
         "particles.0.count", "cannot place", True),
        ("case/fill_jam.yaml", {"particles": [{"type": "random_fill", "material": "sand", "radius": 0.0005,
                                                "region": {"lo": [0.005, 0.005], "hi": [0.02, 0.02]}, "count": 2000, "seed": 1}]},
         "particles.0.count", "cannot place", False),
        ("case/lattice_huge.yaml", {"particles": [{"type": "lattice", "material": "sand", "radius": 1e-9,
                                                    "region": {"lo": [0.005, 0.005], "hi": [0.02, 0.02]}, "spacing": 2e-9}]},
         "particles.0", "more than 5e7", False),
        ("case/coincident_list.yaml", {"particles": [{"type": "list", "material": "sand", "radius": 0.001,
                                                       "positions": [[0.01, 0.01], [0.01, 0.01]]}]}, "particles", "overlap", True),
    ]
    for name, patch, key, reason, ci in extreme:
        tree = yaml.safe_load(CASE_2D)
        tree.update(patch)
        p = c.write(name, dump(tree))
        c.add(name, "case", ["run", p, "--out", os.path.join(c.work, "out", os.path.basename(name))],
              [re.escape(os.path.basename(p)) + r": key '" + re.escape(key), reason], ci)
    # Valid but extreme: a domain of 1e12 m with two grains far apart (the rebuild's sort key overflowed
    # a signed integer): must run to the end, cleanly.
    tree = yaml.safe_load(CASE_2D)
    tree.update({"domain": {"lo": [0, 0], "hi": [1e12, 1e12]},
                 "walls": [{"type": "box", "name": "container", "lo": [0, 0], "hi": [1e12, 1e12], "inside": True, "material": "steel"}],
                 "particles": [{"type": "list", "material": "sand", "radius": 0.001, "positions": [[0.01, 0.01], [9e11, 9e11]]}]})
    p = c.write("case/huge_domain.yaml", dump(tree))
    c.add("case/huge_domain.yaml", "case", ["run", p, "--out", os.path.join(c.work, "out", "huge_domain")], [], True, valid=True)
    # A run that blows up: a time step far above the limit, forced.
    tree = yaml.safe_load(CASE_2D)
    tree["time"] = {"steps": 3000, "dt": 2e-4, "force_dt": True}
    tree["particles"][0]["velocity"] = [0, -3]
    p = c.write("case/blow_up.yaml", dump(tree))
    c.add("case/blow_up.yaml", "case", ["run", p, "--out", os.path.join(c.work, "out", "blow_up")],
          [r"blow_up\.yaml: step \d+ \(t = .*\): particle \d+ and .* overlap by", "stop.max_overlap"], True)


# ---- STL meshes -----------------------------------------------------------------------------------------

def stl_files(c):
    def case_with(mesh, name):
        p = c.write("stl/" + name + ".yaml", CASE_STL.replace("MESH", mesh))
        return p

    def binary(n_declared, triangles, extra=b""):
        out = b"\0" * 80 + struct.pack("<I", n_declared)
        for t in triangles:
            out += struct.pack("<12fH", 0, 0, 1, *t, 0)
        return out + extra

    tri = (0, 0, 0, 0.1, 0, 0, 0, 0.1, 0)
    meshes = [
        ("empty", b"", "empty", False),
        ("junk", "hello world\n", "", True),
        ("no_facets", "solid x\nendsolid x\n", "no facets", False),
        ("nan_vertex", STL_OK.replace("vertex 0.1 0 0", "vertex nan 0 0"), "non-finite vertex", True),
        ("inf_vertex", STL_OK.replace("vertex 0.1 0 0", "vertex 1e999 0 0"), "", False),
        ("degenerate", STL_OK.replace("vertex 0 0.1 0", "vertex 0.2 0 0"), "degenerate", False),
        ("two_numbers", STL_OK.replace("vertex 0.1 0 0", "vertex 0.1 0"), "", False),
        ("word_vertex", STL_OK.replace("vertex 0.1 0 0", "vertex a b c"), "", False),
        ("no_endloop", STL_OK.replace("    endloop\n", ""), "", False),
        ("truncated_binary", binary(10, [tri]), "truncated binary STL", True),
        ("trailing_binary", binary(1, [tri], b"\1\2\3\4\5"), "trailing data", False),
        ("count_max", binary(0xFFFFFFFF, [tri]), "truncated binary STL", True),
        ("nan_binary", binary(1, [(float("nan"),) + tri[1:]]), "non-finite vertex", False),
        ("short_binary", b"\1" * 40, "truncated binary STL", False),
    ]
    for name, data, reason, ci in meshes:
        mesh = c.write("stl/" + name + ".stl", data)
        p = case_with(mesh, name)
        c.add("stl/" + name, "stl", ["check", p], [re.escape(os.path.basename(p)) + r": key 'walls\.0\.file'", re.escape(name + ".stl"), reason], ci)
    # Not regular files, or absurdly large: refused before reading.
    os.makedirs(c.path("stl/a_dir.stl"), exist_ok=True)
    fifo = c.path("stl/fifo.stl")
    if not os.path.exists(fifo):
        os.mkfifo(fifo)
    sparse = c.path("stl/huge.stl")
    with open(sparse, "wb") as f:
        f.truncate(600 << 20)  # sparse: costs no disk
    for name, mesh, reason, ci in [("dev_zero", "/dev/zero", "not a regular file", True),
                                   ("a_dir", c.path("stl/a_dir.stl"), "not a regular file", False),
                                   ("fifo", fifo, "not a regular file", True),
                                   ("huge", sparse, "more than the 512 MiB", True),
                                   ("missing", c.path("stl/missing.stl"), "cannot open", False)]:
        p = case_with(mesh, "special_" + name)
        c.add("stl/special_" + name, "stl", ["check", p], [re.escape(os.path.basename(p)) + r": key 'walls\.0\.file'", reason], ci)


# ---- LAMMPS data files -------------------------------------------------------------------------------------

def data_files(c):
    def case_with(data, name):
        return c.write("data/" + name + ".yaml", CASE_DATA.replace("DATA", data))

    files = [
        ("empty", "", "empty file", False),
        ("no_atoms_line", DATA_HEAD.replace("2 atoms\n", "") + DATA_ATOMS, "before the 'N atoms' header line", False),
        ("negative_atoms", DATA_HEAD.replace("2 atoms", "-2 atoms") + DATA_ATOMS, "negative number of atoms", False),
        ("atoms_1e15", DATA_HEAD.replace("2 atoms", "1000000000000000 atoms") + DATA_ATOMS, "cannot fit in a file", True),
        ("zero_types", DATA_HEAD.replace("1 atom types", "0 atom types") + DATA_ATOMS, "atom types", False),
        ("no_box", DATA_HEAD.replace("0 0.01 zlo zhi\n", "") + DATA_ATOMS, "zlo zhi", False),
        ("few_tokens", DATA_HEAD + "1 1 0.0005 1000 0.002 0.002\n2 1 0.0005 1000 0.006 0.006 0.006\n", "needs 7 values", False),
        ("nan_x", DATA_HEAD + "1 1 0.0005 1000 nan 0.002 0.002\n" + DATA_ATOMS.splitlines()[1] + "\n", "non-finite number 'nan' for x", True),
        ("inf_diameter", DATA_HEAD + "1 1 inf 1000 0.002 0.002 0.002\n" + DATA_ATOMS.splitlines()[1] + "\n", "non-finite number 'inf' for diameter", False),
        ("negative_diameter", DATA_HEAD + "1 1 -0.001 1000 0.002 0.002 0.002\n" + DATA_ATOMS.splitlines()[1] + "\n", "diameter must be > 0", False),
        ("duplicate_id", DATA_HEAD + "1 1 0.0005 1000 0.002 0.002 0.002\n1 1 0.0005 1000 0.006 0.006 0.006\n", "duplicate atom id 1", False),
        ("type_range", DATA_HEAD + "1 7 0.0005 1000 0.002 0.002 0.002\n" + DATA_ATOMS.splitlines()[1] + "\n", "atom type 7 outside", False),
        ("bad_number", DATA_HEAD + "1 1 0.0005 1000 0.00x2 0.002 0.002\n" + DATA_ATOMS.splitlines()[1] + "\n", "bad number", True),
        ("velocity_unknown", DATA_HEAD + DATA_ATOMS + "\nVelocities\n\n1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n", "velocity for unknown atom id 9", False),
        ("two_atoms_sections", DATA_HEAD + DATA_ATOMS + "\nAtoms\n\n" + DATA_ATOMS, "second Atoms section", False),
        ("bonds", DATA_HEAD + DATA_ATOMS + "\nBonds\n\n1 1 1 2\n", "unsupported section 'Bonds'", False),
        ("fewer_atoms", DATA_HEAD + DATA_ATOMS.splitlines()[0] + "\n", "section has 1 lines, header says 2", False),
        ("more_atoms", DATA_HEAD + DATA_ATOMS + "3 1 0.0005 1000 0.008 0.008 0.008\n", "more lines than", False),
        ("long_line", DATA_HEAD + "1" * (3 << 20), "longer than 65536 bytes", True),
        ("binary", bytes(range(256)) * 64, "", False),
        ("coincident", DATA_HEAD + "1 1 0.0005 1000 0.004 0.004 0.004\n2 1 0.0005 1000 0.004 0.004 0.004\n", r"atoms 1 \(line \d+\) and 2 \(line \d+\) .* coincident", True),
        ("near_coincident", DATA_HEAD + "1 1 0.0005 1000 0.004 0.004 0.004\n2 1 0.0005 1000 0.0041 0.004 0.004\n", "coincident", False),
    ]
    for name, data, reason, ci in files:
        f = c.write("data/" + name + ".data", data)
        p = case_with(f, name)
        c.add("data/" + name, "data", ["run", p, "--out", os.path.join(c.work, "out", "data_" + name)],
              [re.escape(os.path.basename(p)) + r": key 'particles\.0", re.escape(name + ".data") + r": (line \d+: )?", reason], ci)
    os.makedirs(c.path("data/a_dir.data"), exist_ok=True)
    fifo = c.path("data/fifo.data")
    if not os.path.exists(fifo):
        os.mkfifo(fifo)
    sparse = c.path("data/huge.data")
    with open(sparse, "wb") as f:
        f.truncate(5 << 30)
    for name, data, reason, ci in [("dev_zero", "/dev/zero", "not a regular file", True),
                                   ("a_dir", c.path("data/a_dir.data"), "not a regular file", False),
                                   ("fifo", fifo, "not a regular file", False),
                                   ("huge", sparse, "more than the 4 GiB", True),
                                   ("missing", c.path("data/missing.data"), "no such file", False)]:
        p = case_with(data, "special_" + name)
        c.add("data/special_" + name, "data", ["run", p, "--out", os.path.join(c.work, "out", "data_special_" + name)],
              [re.escape(os.path.basename(p)) + r": key 'particles\.0", reason], ci)


# ---- observation files and catalogues (diagnose) ---------------------------------------------------------

def checked_key(path, key):
    """The start of a checked reader's message about KEY of the file at PATH ('' for the file itself):
    "FILE: key 'KEY...' (line N)"; the diagnosis's own checks write "FILE: KEY"."""
    base = re.escape(os.path.basename(path))
    return base + (r"( \(line \d+\))?: " if not key else r": (key ')?" + re.escape(key))


def diagnose_inputs(c):
    case = c.write("diag/case.yaml", CASE_2D)
    cat_ok = c.write("diag/cat_ok.yaml", dump(CAT_OK))
    obs_ok = c.write("diag/obs_ok.yaml", dump(OBS_OK))

    def diag(obs, cat, *extra):
        return ["diagnose", "--case", case, "--observed", obs, "--catalogue", cat, "--ensemble", "2", "--design", "2",
                "--repeats", "1", "--no-pairs", "--out", os.path.join(c.work, "out", "diag"), *extra]

    obs_mutations = [
        ("not_map", "just text", "", "expected a map", False),
        ("format", {"format": "csv", "observables": OBS_OK["observables"]}, "format", "must be 'sandshot-observations/1'", True),
        ("no_observables", {"format": "sandshot-observations/1"}, "observables", "non-empty map", False),
        ("item_not_map", {"format": "sandshot-observations/1", "observables": {"kinetic_energy": 3}}, "observables.kinetic_energy", "expected a map", False),
        ("no_value", {"kinetic_energy": {"unit": "J", "uncertainty": 1}}, "observables.kinetic_energy.value", "missing", False),
        ("no_uncertainty", {"kinetic_energy": {"unit": "J", "value": 1}}, "observables.kinetic_energy.uncertainty", "missing", False),
        ("value_word", {"kinetic_energy": {"unit": "J", "value": "abc", "uncertainty": 1}}, "observables.kinetic_energy.value", "expected a number, got 'abc'", True),
        ("value_nan", {"kinetic_energy": {"unit": "J", "value": float("nan"), "uncertainty": 1}}, "observables.kinetic_energy.value", "finite", False),
        ("unit_list", {"kinetic_energy": {"unit": ["J"], "value": 1, "uncertainty": 1}}, "observables.kinetic_energy.unit", "expected a string", True),
        ("uncertainty_zero", {"kinetic_energy": {"unit": "J", "value": 1, "uncertainty": 0}}, "observables.kinetic_energy.uncertainty", "must be > 0", False),
        ("x_and_t", {"kinetic_energy": {"unit": "J", "value": [1], "uncertainty": 1, "x": [0], "t": [0]}}, "observables.kinetic_energy", "not both", False),
        ("length", {"kinetic_energy": {"unit": "J", "value": [1, 2], "uncertainty": 1, "t": [0]}}, "observables.kinetic_energy.value", "has 2 entries", False),
        ("unknown_key", {"kinetic_energy": {"unit": "J", "value": 1, "uncertainty": 1, "colour": "red"}}, "observables.kinetic_energy.colour", "unknown key", False),
        ("set_not_list", {"kinetic_energy": {"unit": "J", "value": 1, "uncertainty": 1, "set": "a=b"}}, "observables.kinetic_energy.set", "expected a sequence", False),
        ("set_no_eq", {"kinetic_energy": {"unit": "J", "value": 1, "uncertainty": 1, "set": ["ab"]}}, "observables.kinetic_energy.set", "is not key=value", False),
        ("realizations", {"kinetic_energy": {"unit": "J", "value": 1, "uncertainty": 1, "realizations": 0.5}}, "observables.kinetic_energy.realizations", "whole number", False),
        ("name_map", {"format": "sandshot-observations/1", "observables": {"kinetic_energy": {"unit": {"a": 1}, "value": 1, "uncertainty": 1}}},
         "observables.kinetic_energy.unit", "expected a string", False),
        ("never_produced", {"t9_robust": {"unit": "s", "value": 0.1, "uncertainty": 0.01}}, "observables.t9_robust", "never produces 't9_robust'", True),
    ]
    for name, tree, key, reason, ci in obs_mutations:
        if isinstance(tree, dict) and "format" not in tree:
            tree = {"format": "sandshot-observations/1", "observables": tree}
        p = c.write(f"diag/obs_{name}.yaml", tree if isinstance(tree, str) else dump(tree))
        c.add(f"diag/obs_{name}", "observations", diag(p, cat_ok), [checked_key(p, key), reason], ci)
    p = c.write("diag/obs_syntax.yaml", "format: [sandshot\n")
    c.add("diag/obs_syntax", "observations", diag(p, cat_ok), [r"obs_syntax\.yaml \(line \d+\): not valid YAML"], False)

    def effect(**kw):
        e = {"set": ["interactions.0.friction={value}"], "parameter": {"name": "mu", "unit": "1", "prior": [0.2, 0.8], "baseline": 0.5}}
        e.update(kw)
        return e

    cat_mutations = [
        ("not_map", "- a\n- b\n", "", "expected a map", False),
        ("format", {"format": "x", "effects": {"f": effect()}}, "format", "must be 'sandshot-effects/1'", False),
        ("unknown_top", {"format": "sandshot-effects/1", "effects": {"f": effect()}, "seeds": 1}, "seeds", "unknown key", False),
        ("empty", {"format": "sandshot-effects/1", "effects": {}}, "effects", "non-empty map", False),
        ("traversal", {"format": "sandshot-effects/1", "effects": {"../../escape": effect()}}, "effects.../../escape", "names its run folders", True),
        ("slash", {"format": "sandshot-effects/1", "effects": {"a/b": effect()}}, "effects.a/b", "names its run folders", False),
        ("dot", {"format": "sandshot-effects/1", "effects": {".": effect()}}, "effects..", "names its run folders", False),
        ("dash", {"format": "sandshot-effects/1", "effects": {"-rf": effect()}}, "effects.-rf", "names its run folders", False),
        ("not_map_effect", {"format": "sandshot-effects/1", "effects": {"f": 3}}, "effects.f", "expected a map", False),
        ("no_set", {"format": "sandshot-effects/1", "effects": {"f": {"parameter": effect()["parameter"]}}}, "effects.f.set", "expected a sequence", False),
        ("no_value", {"format": "sandshot-effects/1", "effects": {"f": effect(set=["interactions.0.friction=0.3"])}}, "effects.f.set", "no assignment uses", False),
        ("set_map", {"format": "sandshot-effects/1", "effects": {"f": effect(set=[{"a": 1}])}}, "effects.f.set.0", "expected a string", True),
        ("set_no_eq", {"format": "sandshot-effects/1", "effects": {"f": effect(set=["friction"])}}, "effects.f.set", "is not key=value", False),
        ("no_parameter", {"format": "sandshot-effects/1", "effects": {"f": {"set": ["a={value}"]}}}, "effects.f.parameter", "expected", False),
        ("prior_word", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": ["low", 1], "baseline": 0.5})}},
         "effects.f.parameter.prior.0", "expected a number, got 'low'", True),
        ("prior_one", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": [1], "baseline": 0.5})}},
         "effects.f.parameter.prior", r"expected \[lo, hi\]", False),
        ("prior_order", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": [1, 0], "baseline": 0.5})}},
         "effects.f.parameter.prior", "hi must exceed lo", False),
        ("baseline_out", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": [0, 1], "baseline": 5})}},
         "effects.f.parameter.baseline", "within the prior", False),
        ("baseline_nan", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": [0, 1], "baseline": float("nan")})}},
         "effects.f.parameter.baseline", "finite", False),
        ("name_list", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": ["mu"], "prior": [0, 1], "baseline": 0.5})}},
         "effects.f.parameter.name", "expected a string", False),
        ("seed_keys", {"format": "sandshot-effects/1", "seed_keys": "seed", "effects": {"f": effect()}}, "seed_keys", "expected a sequence", False),
        ("param_key", {"format": "sandshot-effects/1", "effects": {"f": effect(parameter={"name": "mu", "prior": [0, 1], "baseline": 0.5, "step": 1})}},
         "effects.f.parameter.step", "unknown key", False),
    ]
    for name, tree, key, reason, ci in cat_mutations:
        p = c.write(f"diag/cat_{name}.yaml", tree if isinstance(tree, str) else dump(tree))
        c.add(f"diag/cat_{name}", "catalogue", diag(obs_ok, p), [checked_key(p, key), reason], ci)
    p = c.write("diag/cat_syntax.yaml", "effects: {a: [\n")
    c.add("diag/cat_syntax", "catalogue", diag(obs_ok, p), [r"cat_syntax\.yaml \(line \d+\): not valid YAML"], False)


# ---- checkpoints ---------------------------------------------------------------------------------------

def checkpoints(c):
    base = c.write("ckpt/case.yaml", CASE_2D)
    junk = [
        ("garbage.h5", b"not a checkpoint\n", "not an HDF5 file", True),
        ("empty.h5", b"", "empty file", False),
        ("signature_only.h5", b"\x89HDF\r\n\x1a\n" + b"\0" * 100, "HDF5 cannot open it", True),
        ("truncated.h5", b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 20, "HDF5 cannot open it|truncated|corrupt", False),
    ]
    for name, data, reason, ci in junk:
        p = c.write("ckpt/" + name, data)
        c.add("ckpt/" + name, "checkpoint", ["run", base, "--out", os.path.join(c.work, "out", "ckpt_" + name), "--restart", p],
              [re.escape(name) + ": ", reason], ci)
    os.makedirs(c.path("ckpt/dir.h5"), exist_ok=True)
    c.add("ckpt/dir.h5", "checkpoint", ["run", base, "--out", os.path.join(c.work, "out", "ckpt_dir"), "--restart", c.path("ckpt/dir.h5")],
          [r"dir\.h5: not a regular file"], False)


# ---- command lines --------------------------------------------------------------------------------------

def command_lines(c):
    case = c.write("cli/case.yaml", CASE_2D)
    obs = c.write("cli/obs.yaml", dump(OBS_OK))
    cat = c.write("cli/cat.yaml", dump(CAT_OK))
    out = os.path.join(c.work, "out", "cli")
    afile = c.write("cli/a_file", "x")
    diag = ["diagnose", "--case", case, "--observed", obs, "--catalogue", cat, "--out", out]
    lines = [
        ("set_no_eq", ["check", case, "--set", "time.steps"], [r"--set time\.steps: expected KEY\.PATH=VALUE"], True),
        ("set_unknown", ["check", case, "--set", "time.stepz=3"], [r"case\.yaml: key 'time\.stepz' \(--set time\.stepz=3\): unknown key"], True),
        ("set_word", ["check", case, "--set", "time.steps=many"], [r"case\.yaml: key 'time\.steps' \(--set time\.steps=many\): expected an integer"], False),
        ("set_remove_missing", ["check", case, "--set", "probes=~"], [r"--set probes=~.*not in the case"], False),
        ("set_into_value", ["check", case, "--set", "dimension.x=1"], [r"'dimension' is a value, not a map"], False),
        ("restart_missing", ["run", case, "--out", out + "1", "--restart", c.path("cli/nope.h5")], [r"nope\.h5: no such file"], True),
        ("restart_latest_none", ["run", case, "--out", out + "2", "--restart", "latest"], [r"checkpoints: no valid checkpoint"], False),
        ("overwrite_restart", ["run", case, "--out", out + "3", "--overwrite", "--restart", "latest"], [r"--overwrite starts a run afresh"], False),
        ("out_is_file", ["run", case, "--out", afile], [r"a_file: the output folder \(--out\) is a file"], True),
        ("out_under_file", ["run", case, "--out", afile + "/sub"], [r"a_file/sub: cannot create the output folder"], False),
        ("case_missing", ["run", c.path("cli/nope.yaml")], [r"nope\.yaml"], False),
        ("case_dir", ["check", c.path("cli")], [r"cli"], False),
        ("observe_seeds0", ["observe", case, "--seeds", "0", "--out", out + ".yaml"], [r"--seeds must be at least 1"], False),
        ("observe_noise", ["observe", case, "--seeds", "1", "--noise", "s", "--out", out + ".yaml"], [r"--noise: 's' is not UNIT=SD"], False),
        ("observe_noise_neg", ["observe", case, "--seeds", "1", "--noise", "s=-1", "--out", out + ".yaml"], [r"--noise: 's=-1': must be >= 0"], False),
        ("observe_names", ["observe", case, "--seeds", "1", "--observables", "nope", "--out", out + ".yaml"], [r"--observables: 'nope' is not in the case's observables\.json"], True),
        ("alpha_nan", diag + ["--alpha", "nan"], [r"--alpha must be a significance level in \(0, 1\), got"], True),
        ("alpha_2", diag + ["--alpha", "2"], [r"--alpha must be a significance level"], False),
        ("alpha_word", diag + ["--alpha", "often"], [r"--alpha"], False),
        ("ensemble_1", diag + ["--ensemble", "1"], [r"--ensemble must be at least 2"], False),
        ("design_1", diag + ["--design", "1"], [r"--design must be at least 2"], False),
        ("repeats_0", diag + ["--repeats", "0"], [r"--repeats must be at least 1"], False),
        ("effects_unknown", diag + ["--effects", "nope"], [r"--effects: 'nope' is not in .*cat\.yaml"], True),
        ("calibration_unknown", diag + ["--calibration", "nope"], [r"--calibration: 'nope' is not an observation of .*obs\.yaml"], False),
        ("observed_missing", ["diagnose", "--case", case, "--observed", c.path("cli/none.yaml"), "--out", out], [r"none\.yaml"], False),
        ("catalogue_missing", ["diagnose", "--case", case, "--observed", obs, "--catalogue", c.path("cli/none.yaml"), "--out", out],
         [r"none\.yaml: cannot open the effects catalogue"], False),
        ("unknown_option", ["run", case, "--frobnicate"], [r"frobnicate"], False),
    ]
    for name, args, expect, ci in lines:
        c.add("cli/" + name, "command line", args, expect, ci)


def build(work):
    c = Corpus(work)
    for d in (c.dir, os.path.join(work, "out")):  # the runs' folders too: a second pass must start afresh
        if os.path.isdir(d):
            shutil.rmtree(d)
    os.makedirs(c.dir)
    case_files(c)
    stl_files(c)
    data_files(c)
    diagnose_inputs(c)
    checkpoints(c)
    command_lines(c)
    return c


def sanitized(binary):
    try:
        out = subprocess.run(["ldd", binary], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return False
    return "libasan" in out


def run_one(binary, case, asan, work):
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    preexec = None
    if asan:
        env["ASAN_OPTIONS"] = (f"detect_leaks=0:max_allocation_size_mb={ALLOC_MB}:allocator_may_return_null=0:"
                               f"hard_rss_limit_mb={2 * ALLOC_MB}:halt_on_error=1")
        env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    else:
        import resource

        def preexec():
            resource.setrlimit(resource.RLIMIT_AS, (4 * ALLOC_MB << 20, 4 * ALLOC_MB << 20))
    out_dir = os.path.join(work, "out")
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.time()
    try:
        p = subprocess.run([binary, *case["args"]], capture_output=True, timeout=LIMIT_S, env=env, preexec_fn=preexec,
                           stdin=subprocess.DEVNULL)
        rc, text = p.returncode, (p.stdout + p.stderr).decode("utf-8", "replace")
    except subprocess.TimeoutExpired as e:
        rc, text = None, ((e.stdout or b"") + (e.stderr or b"")).decode("utf-8", "replace")
    took = time.time() - t0
    if rc is None:
        return "hang", f"no end within {LIMIT_S} s", took, text
    # An error is a status 1..127 (CLI11 uses 100-115 for command-line errors); a signal is a crash.
    if CRASH.search(text) or rc < 0 or rc >= 128:
        what = CRASH.search(text)
        return "crash", f"status {rc}" + (f", '{what.group(0)}'" if what else ""), took, text
    if case["valid"]:
        return ("ok", "", took, text) if rc == 0 else ("message", f"a valid input failed (status {rc}): " + text.strip()[-300:], took, text)
    if rc == 0:
        return "accepted", "status 0 (the input was accepted)", took, text
    errors = [line for line in text.splitlines() if line.startswith("sandshot: error") or line.startswith("Error:") or "--" in line[:3]]
    for pattern in case["expect"]:
        if pattern and not re.search(pattern, text):
            return "message", f"the error does not match /{pattern}/: " + (errors[0] if errors else text.strip()[-300:]), took, text
    return "ok", "", took, text


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--subset", choices=["all", "ci"], default="all")
    ap.add_argument("--list", action="store_true", help="only list the inputs")
    ap.add_argument("--only", default="", help="regex on input names")
    ap.add_argument("--jobs", type=int, default=2, help="inputs run at once")
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    c = build(work)
    cases = [k for k in c.cases if (a.subset == "all" or k["ci"]) and re.search(a.only, k["name"])]
    if a.list:
        for k in cases:
            print(f"{k['kind']:13s} {k['name']}")
        print(f"{len(cases)} inputs")
        return 0
    asan = sanitized(a.bin)
    tally, failures, kinds = {}, [], {}
    t_all = time.time()
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        results = list(pool.map(lambda k: run_one(a.bin, k, asan, work), cases))
    for k, (verdict, why, took, text) in zip(cases, results):
        tally[verdict] = tally.get(verdict, 0) + 1
        kinds.setdefault(k["kind"], [0, 0])
        kinds[k["kind"]][0] += 1
        kinds[k["kind"]][1] += verdict == "ok"
        if verdict != "ok":
            failures.append((k, verdict, why, text))
            print(f"FAIL {k['name']} [{verdict}, {took:.1f} s]: {why}")
    print(f"corpus ({'ASan/UBSan build' if asan else 'no sanitizers'}, limit {LIMIT_S} s, allocations <= {ALLOC_MB} MiB): "
          f"{len(cases)} inputs in {time.time() - t_all:.0f} s; " +
          ", ".join(f"{n} {v}" for v, n in sorted(tally.items())))
    print("by kind: " + ", ".join(f"{kd} {ok}/{n}" for kd, (n, ok) in sorted(kinds.items())))
    with open(os.path.join(work, "summary.json"), "w") as f:
        json.dump({"inputs": len(cases), "tally": tally, "by_kind": kinds, "sanitizers": asan,
                   "failures": [{"name": k["name"], "verdict": v, "why": w, "output": t[-2000:]} for k, v, w, t in failures]}, f, indent=1)
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
