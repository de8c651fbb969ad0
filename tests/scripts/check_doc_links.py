#!/usr/bin/python3
"""ctest `doc_links` (label unit): the links of the project's Markdown documents resolve. Checked in every
*.md outside build trees: each relative Markdown link or image `[text](path)` (from the document's
folder, an anchor `#...` cut off), and each repository path written in backticks (`cases/results/chamber.md`,
`tests/scripts/check_layering.py`: a word starting with a top folder of the repository, without
wildcards, braces or placeholders) must name a file or folder of the tree.

Usage: check_doc_links.py ROOT    (exit 1 and one line per broken link, FILE:LINE: target)
"""
import re
import sys
from pathlib import Path

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
TICKED = re.compile(r"`([^`\s]+)`")
TOP = ("cases/", "tests/", "src/", "include/", "jobscripts/", "bench/", "cmake/", ".ci/")
# Placeholders and patterns, not files; cases/data/chains/ is made by `cases/tools/carry.py save`.
NOT_A_PATH = re.compile(r"[*{}<>$]|\.\.\.|^cases/data/chains/")


def documents(root):
    for p in sorted(root.rglob("*.md")):
        rel = p.relative_to(root)
        if rel.parts[0] in ("build", ".git") or {"layering_fixture", "doc_links_fixture"} & set(rel.parts[:-1]):
            continue
        yield p


def main(root):
    problems, checked = [], 0
    for doc in documents(root):
        name = doc.relative_to(root).as_posix()
        for n, line in enumerate(doc.read_text(errors="replace").splitlines(), 1):
            for m in LINK.finditer(line):
                target = m.group(1).split("#", 1)[0]
                if not target or re.match(r"^[a-z]+:", target):
                    continue
                checked += 1
                if not (doc.parent / target).exists():
                    problems.append(f"{name}:{n}: link to {m.group(1)}: no such file")
            for m in TICKED.finditer(line):
                word = m.group(1).rstrip(".,;:)")
                if not word.startswith(TOP) or NOT_A_PATH.search(word):
                    continue
                checked += 1
                if not (root / word).exists():
                    problems.append(f"{name}:{n}: `{word}`: no such file in the repository")
    for p in problems:
        print(p)
    print(f"{checked} links checked, {len(problems)} broken")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(Path(sys.argv[1])))
