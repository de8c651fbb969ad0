#!/usr/bin/python3
"""The module floors of Sandshot, checked: every `#include <sandshot/MODULE/...>` of src/ and
include/sandshot/ must name the file's own module or one on a lower floor, and MPI is called only in
the modules that own it, and random numbers come only from core's stream (core/random.hpp). ARCHITECTURE.md explains the floors; this table is where they are defined.

Usage: check_layering.py ROOT    (exit 1 and one line per violation, FILE:LINE: reason)
"""
import re
import sys
from pathlib import Path

# Lowest first. A module may include its own headers and those of modules on lower floors, never one
# of its own floor or above, so the module graph has no cycle.
FLOORS = [
    ["core"],                 # vectors, particle storage and its field table
    ["contact", "geometry"],  # the contact law; walls
    ["neighbor"],             # cell and Verlet lists, contact histories
    ["parallel"],             # decomposition, communication verbs, collectives: the MPI of the code
    ["io"],                   # the typed case and its parser, HDF5 files, checkpoints, thermo lines
    ["effects"],              # body forces a diagnosis switches on (air drag, the Darcy gas)
    ["engine"],               # the Simulation (the step), time step, generators, invariant checks
    ["cases"],                # sources, probes, stop rules: hooks on the Simulation
    ["driver"],               # run_case: a whole run with its files
    ["diagnose"],             # observe and diagnose: ensembles of runs
    ["app"],                  # the executable
]

# Files whose module is not their folder's (relative to src/ or include/sandshot/, without suffix).
# run_case lives in engine/ until the diagnose split (which includes it as engine/run.hpp) has merged.
MODULE_OF_FILE = {"engine/run": "driver"}

# The modules that may call MPI themselves; everyone else goes through parallel/ (collectives.hpp).
MPI_MODULES = {"parallel", "io", "app"}
# Known MPI calls outside them, to be moved: file -> why it is allowed for now.
MPI_ALLOWED = {}

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]sandshot/([a-z_0-9]+)/')
QUOTED_UP = re.compile(r'^\s*#\s*include\s*"[^"]*\.\./')
MPI_CALL = re.compile(r"\bMPI_[A-Z][a-z_]+\s*\(")
# One random stream (core/random.hpp): the standard engines and distributions give other numbers with
# other standard libraries, so they may not appear elsewhere.
OWN_RANDOM = re.compile(r"\bstd::(mt19937\w*|minstd_rand\w*|default_random_engine|random_device|\w+_distribution)\b|\b(s?rand)\s*\(")
RANDOM_HOME = {"src/core/random.cpp", "include/sandshot/core/random.hpp"}


def module_of(rel):
    """rel: path below src/ or include/sandshot/."""
    stem = str(rel.with_suffix(""))
    return MODULE_OF_FILE.get(stem, rel.parts[0])


def strip_comment(line):
    return line.split("//", 1)[0]


def main(root):
    floor = {m: i for i, ms in enumerate(FLOORS) for m in ms}
    problems, mpi_seen = [], set()
    files = []
    for base in (root / "src", root / "include" / "sandshot"):
        files += [(f, f.relative_to(base)) for f in sorted(base.rglob("*")) if f.suffix in (".hpp", ".cpp", ".h")]
    if not files:
        problems.append(f"{root}: no sources under src/ or include/sandshot/")
    for path, rel in files:
        name = path.relative_to(root).as_posix()
        mod = module_of(rel)
        if mod not in floor:
            problems.append(f"{name}: module '{mod}' is on no floor (add it to FLOORS in tests/scripts/check_layering.py)")
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if m:
                target = m.group(1)
                inc = line.split("sandshot/", 1)[1].split(">")[0].split('"')[0]
                tmod = module_of(Path(inc))
                if tmod not in floor:
                    problems.append(f"{name}:{n}: includes '{inc}' of module '{tmod}', which is on no floor")
                elif tmod != mod and floor[tmod] >= floor[mod]:
                    how = "same floor" if floor[tmod] == floor[mod] else "upward"
                    problems.append(f"{name}:{n}: {mod} includes {target}/ ({inc}): {how} include "
                                    f"({mod} is on floor {floor[mod]}, {tmod} on floor {floor[tmod]})")
            if QUOTED_UP.match(line):
                problems.append(f"{name}:{n}: quoted include out of its folder; use <sandshot/...>")
            if mod not in MPI_MODULES and MPI_CALL.search(strip_comment(line)):
                if name in MPI_ALLOWED:
                    mpi_seen.add(name)
                else:
                    call = MPI_CALL.search(strip_comment(line)).group(0).rstrip("( ")
                    problems.append(f"{name}:{n}: {call} in module {mod}; MPI is called only in "
                                    f"{', '.join(sorted(MPI_MODULES))} (use parallel/collectives.hpp)")
            if name not in RANDOM_HOME and OWN_RANDOM.search(strip_comment(line)):
                what = OWN_RANDOM.search(strip_comment(line)).group(0).rstrip("( ")
                problems.append(f"{name}:{n}: {what}: draw from core's SplitMix64 (core/random.hpp), the one "
                                f"random stream that gives the same numbers with every standard library")
    for name in sorted(n for n in set(MPI_ALLOWED) - mpi_seen if (root / n).exists()):
        print(f"note: {name} no longer calls MPI; remove it from MPI_ALLOWED")
    for p in problems:
        print(p)
    print(f"{len(files)} files, {len(problems)} layering violations")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(Path(sys.argv[1])))
