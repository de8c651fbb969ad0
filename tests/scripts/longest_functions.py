#!/usr/bin/python3
"""The longest functions of a C++ source tree, by line count (brace matching; comments, strings and
character literals are skipped, so a brace in them does not count).

Usage: longest_functions.py [ROOT] [-n N]    (default: src/ of the repository holding this script, N = 10)

A function is a top-level brace block (outside any function, inside namespaces, classes and structs) whose
head, the text since the previous ';', '{' or '}', ends in a parameter list: `name(...)`, optionally
followed by const, noexcept, override, an initializer list or a trailing return type. Lambdas and local
classes count as part of the function they are in. Lines: from the line of the name to the closing brace.
"""
import argparse
import re
import sys
from pathlib import Path

KEYWORDS = {"if", "for", "while", "switch", "catch", "return", "sizeof", "alignof", "decltype", "static_assert"}
CONTAINERS = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$|\bextern\s+\"C\"\s*$")


def code_only(text):
    """The text with comments, string and char literals blanked (newlines kept, so lines still count)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + "".join(ch if ch == "\n" else " " for ch in text[i + 2:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            # a digit separator (1'000) is not a char literal
            if c == "'" and i > 0 and text[i - 1].isalnum() and re.match(r"[0-9a-fA-F]", text[i + 1:i + 2] or " "):
                out.append(" ")
                i += 1
                continue
            out.append(c + " " * (j - i - 2) + c if j - i >= 2 else c)
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def function_name(head):
    """The function's name if the head (text before a '{') is a function definition, else None."""
    head = re.sub(r"#[^\n]*", " ", head)  # preprocessor lines
    head = " ".join(head.split())
    if "=" in head.split("(")[0] and "operator" not in head.split("(")[0]:
        return None  # an initialiser: `auto x = ...{`, `T v[] = {`
    # The parameter list: the first top-level '(' right after a name, and its ')'.
    for m in re.finditer(r"(?:operator\s*(?:\(\)|[^\s(]+)|~?[A-Za-z_][A-Za-z_0-9]*)\s*\(", head):
        name_end = m.end() - 1
        depth = 0
        for k in range(name_end, len(head)):
            if head[k] == "(":
                depth += 1
            elif head[k] == ")":
                depth -= 1
                if depth == 0:
                    break
        else:
            return None
        tail = head[k + 1:]
        if not re.fullmatch(r"\s*((const|noexcept(\([^)]*\))?|override|final|mutable|&&|&|->[^:{]*)\s*)*(:[^:].*)?", tail):
            return None
        # the qualified name: Class::name
        q = re.search(r"((?:[A-Za-z_][A-Za-z_0-9]*\s*(?:<[^<>]*>)?\s*::\s*)*)" + re.escape(head[m.start():name_end].rstrip()) + r"\s*$",
                      head[:name_end])
        name = re.sub(r"\s+", "", (q.group(0) if q else head[m.start():name_end]))
        if name.split("::")[-1] in KEYWORDS:
            return None
        return name
    return None


def functions(path):
    text = code_only(path.read_text(errors="replace"))
    found = []
    stack = []  # per open brace: "container" or ("function", name, start line)
    head_start = 0
    line_of = lambda pos: text.count("\n", 0, pos) + 1
    i = 0
    while i < len(text):
        c = text[i]
        in_function = any(isinstance(s, tuple) for s in stack)
        if c == "{":
            if in_function:
                stack.append("block")
            else:
                head = text[head_start:i]
                name = function_name(head)
                if name and not CONTAINERS.search(" ".join(head.split())):
                    m = re.search(re.escape(name.split("::")[-1].replace(" ", "")) + r"\s*\(", head.replace(" ", " "))
                    start = line_of(head_start + (m.start() if m else 0) + len(head) - len(head.lstrip()))
                    stack.append(("function", name, start))
                else:
                    stack.append("container")
            head_start = i + 1
        elif c == "}":
            top = stack.pop() if stack else None
            if isinstance(top, tuple):
                found.append((line_of(i) - top[2] + 1, top[1], top[2]))
            head_start = i + 1
        elif c == ";" and not in_function:
            head_start = i + 1
        i += 1
    return found


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=str(Path(__file__).resolve().parents[2] / "src"))
    ap.add_argument("-n", type=int, default=10)
    a = ap.parse_args(argv)
    root = Path(a.root)
    rows = []
    for f in sorted(root.rglob("*")):
        if f.suffix in (".cpp", ".hpp", ".h", ".cc"):
            rows += [(n, name, f"{f.relative_to(root.parent).as_posix()}:{line}") for n, name, line in functions(f)]
    rows.sort(key=lambda r: (-r[0], r[2]))
    print("| lines | function | where |\n|---|---|---|")
    for n, name, where in rows[:a.n]:
        print(f"| {n} | `{name}` | {where} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
