"""The field table of include/sandshot/core/fields.hpp (SANDSHOT_PARTICLE_FIELDS, SANDSHOT_HISTORY_FIELDS) for the
checks of the files derived from it (check_xdmf.py, pv_check.py): each row as a dict with type, name, unit and
phases (the set of in_* flags). Usage: particle_fields(SOURCE_DIR), history_fields(SOURCE_DIR)."""
import os
import re

ROW = re.compile(r'X\(([\w:]+), (\w+), "([^"]*)", ([^,]+),')


def _rows(src, macro):
    lines = open(os.path.join(src, "include/sandshot/core/fields.hpp")).read().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith(f"#define {macro}(X)"))
    body = []
    for line in lines[start + 1:]:
        body.append(line.rstrip("\\").strip())
        if not line.rstrip().endswith("\\"):
            break
    rows = [{"type": t, "name": n, "unit": u, "phases": set(re.findall(r"in_\w+", p))}
            for t, n, u, p in ROW.findall(" ".join(body))]
    assert rows, f"no rows in {macro}"
    return rows


def particle_fields(src):
    return _rows(src, "SANDSHOT_PARTICLE_FIELDS")


def history_fields(src):
    return _rows(src, "SANDSHOT_HISTORY_FIELDS")
