#!/usr/bin/python3
"""Carry unfinished runs from one machine to the next through the repository.

A run longer than a sitting (the paper-preset 2-D shot, the 3-D pile points) goes on as a restart chain,
but out/ stays on the machine it ran on. `save` copies each run's newest checkpoint, with its log.txt,
study.log and observables_partial.json, into cases/data/chains/, which mirrors out/; commit that folder
(the three text files with this machine's paths made relative to the tree, or cut to their last name).
On the next machine `restore` copies it back into out/, and the run goes on with `--restart latest`
(study.py does that by itself for a point that has checkpoints).

    cases/tools/carry.py save out/paper2d/chamber_2d_2.0bar out/studies/pile3d/W0.3_mur0.2   # after SIGUSR1
    cases/tools/carry.py restore          # cases/data/chains/* -> out/ (never over a later checkpoint)
    cases/tools/carry.py list             # what is carried: step, simulated time, particles, bytes
    cases/tools/carry.py drop out/paper2d/chamber_2d_2.0bar   # a finished run: its carried state goes

Only the newest checkpoint of a run is carried (an older one in the chain folder is removed), so the
repository holds one state per unfinished run (~280-370 bytes per particle: 2-D shot, 3-D bed). A checkpoint is written
verified (.tmp, re-read, renamed); `save` reads only its step, time and particle count, and the restart
checks its checksums and refuses a damaged or foreign file with a message.
"""
import argparse
import glob
import os
import re
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "out")
CHAINS = os.path.join(ROOT, "cases", "data", "chains")
COMPANIONS = ("log.txt", "study.log", "observables_partial.json")


def checkpoints(run_dir):
    """The run's checkpoint files, newest (highest step) last."""
    files = glob.glob(os.path.join(run_dir, "checkpoints", "ckpt-*.h5"))
    step = lambda f: int(re.search(r"ckpt-(\d+)\.h5$", f).group(1))  # noqa: E731
    return sorted(files, key=step)


def state(path):
    import h5py
    with h5py.File(path, "r") as f:
        a = f["state"].attrs
        return int(a["step"]), float(a["time"]), int(a["particles"])


def relative_to_out(run_dir):
    rel = os.path.relpath(os.path.abspath(run_dir), OUT)
    if rel.startswith(".."):
        sys.exit(f"carry.py: {run_dir} is not under {OUT}: only runs in out/ are carried")
    return rel


def save(run_dirs):
    for run in run_dirs:
        rel = relative_to_out(run)
        ckpts = checkpoints(run)
        if not ckpts:
            sys.exit(f"carry.py: {run}/checkpoints holds no ckpt-*.h5: stop the run with SIGUSR1 first")
        if os.path.exists(os.path.join(run, "observables.json")):
            sys.exit(f"carry.py: {run} has finished (observables.json): nothing to carry; `drop` it instead")
        newest = ckpts[-1]
        step, t, n = state(newest)
        dest = os.path.join(CHAINS, rel)
        os.makedirs(os.path.join(dest, "checkpoints"), exist_ok=True)
        for old in checkpoints(dest):
            os.remove(old)
        shutil.copy2(newest, os.path.join(dest, "checkpoints"))
        for name in COMPANIONS:
            src = os.path.join(run, name)
            if os.path.exists(src):
                with open(src) as f:
                    text = f.read()
                with open(os.path.join(dest, name), "w") as f:
                    f.write(portable(text))
        print(f"saved {rel}: step {step}, t = {t:.4f} s, {n} particles, {os.path.getsize(newest)} bytes -> "
              f"{os.path.relpath(dest, ROOT)}")


def portable(text):
    """The text with no path of this machine (the repository is committed): paths in the tree become relative
    to its root, and any other absolute path keeps only its last name (".../sandshot")."""
    text = text.replace(ROOT + os.sep, "")
    return re.sub(r"(?<![\w.~-])/(?:[^\s/'\"]+/)+([^\s/'\"]+)", r".../\1", text)


def carried_runs():
    """The run folders under cases/data/chains that hold a checkpoint, sorted."""
    found = glob.glob(os.path.join(CHAINS, "**", "checkpoints", "ckpt-*.h5"), recursive=True)
    return sorted({os.path.dirname(os.path.dirname(c)) for c in found})


def restore():
    runs = carried_runs()
    if not runs:
        print("carry.py: nothing carried in cases/data/chains")
    for carried in runs:
        rel = os.path.relpath(carried, CHAINS)
        run = os.path.join(OUT, rel)
        mine = checkpoints(carried)[-1]
        step, t, n = state(mine)
        there = checkpoints(run)
        step_there = state(there[-1])[0] if there else -1
        if step_there >= step:
            print(f"kept {rel}: out/ already holds step {step_there} (carried: {step})")
            continue
        os.makedirs(os.path.join(run, "checkpoints"), exist_ok=True)
        shutil.copy2(mine, os.path.join(run, "checkpoints"))
        for name in COMPANIONS:
            if os.path.exists(os.path.join(carried, name)):
                shutil.copy2(os.path.join(carried, name), run)
        print(f"restored {rel}: step {step}, t = {t:.4f} s, {n} particles (go on with --restart latest)")


def listing():
    for carried in carried_runs():
        c = checkpoints(carried)[-1]
        step, t, n = state(c)
        print(f"{os.path.relpath(carried, CHAINS)}: step {step}, t = {t:.4f} s, {n} particles, {os.path.getsize(c)} bytes")


def drop(run_dirs):
    for run in run_dirs:
        dest = os.path.join(CHAINS, relative_to_out(run))
        if not os.path.isdir(dest):
            sys.exit(f"carry.py: {os.path.relpath(dest, ROOT)} does not exist: nothing carried for {run}")
        shutil.rmtree(dest)
        print(f"dropped {os.path.relpath(dest, ROOT)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=["save", "restore", "list", "drop"])
    ap.add_argument("runs", nargs="*", help="run folders under out/ (save, drop)")
    a = ap.parse_args()
    if a.action in ("save", "drop") and not a.runs:
        ap.error(f"{a.action} needs one or more run folders under out/")
    if a.action == "save":
        save(a.runs)
    elif a.action == "restore":
        restore()
    elif a.action == "list":
        listing()
    else:
        drop(a.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
