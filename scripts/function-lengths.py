#!/usr/bin/env python3
"""Lists the longest function bodies of C++ files: lines from the signature
to the closing brace. A block is a function when the text before its brace
ends in ')' (optionally followed by const, noexcept, override, an
initializer list or a trailing return type) and is not a control statement
or a lambda inside another function (lambdas count toward their function).

    python3 scripts/function-lengths.py passes mapping [--top N] [--over N]
"""
import argparse
import pathlib
import re

CONTROL = re.compile(r"^(if|for|while|switch|catch|else|do|return)\b")


def strip(text):
    """Comments, strings and character literals blanked, newlines kept."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        elif c == "#":  # preprocessor line
            j = text.find("\n", i)
            i = n if j < 0 else j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = strip(path.read_text())
    stack = []  # (kind, start line, name)
    head_start = 0
    for i, c in enumerate(text):
        if c in ";":
            head_start = i + 1
        elif c == "{":
            head = text[head_start:i].strip()
            inside_function = any(k == "fn" for k, _, _ in stack)
            sig = re.sub(r"\s+", " ", head)
            is_fn = (not inside_function and ")" in sig and not CONTROL.match(sig)
                     and not re.match(r"^(struct|class|namespace|enum|union)\b", sig)
                     and "=" not in sig.split("(")[0])
            line = text.count("\n", 0, head_start + len(text[head_start:i]) - len(text[head_start:i].lstrip())) + 1
            name = sig.split("(")[0].split()[-1] if is_fn and sig.split("(")[0].split() else sig[:40]
            stack.append(("fn" if is_fn else "block", line, name))
            head_start = i + 1
        elif c == "}":
            if stack:
                kind, start, name = stack.pop()
                if kind == "fn":
                    yield name, start, text.count("\n", 0, i) + 1 - start + 1
            head_start = i + 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--over", type=int, default=0, help="exit 1 when a function is longer")
    a = ap.parse_args()
    found = []
    for d in a.dirs:
        root = pathlib.Path(d)
        for p in [root] if root.is_file() else sorted(root.rglob("*")):
            if p.suffix in (".cpp", ".h", ".cc", ".hpp"):
                found += [(n, p, s, name) for name, s, n in functions(p)]
    found.sort(key=lambda f: -f[0])
    for n, p, s, name in found[: a.top]:
        print(f"{n:5d}  {p}:{s}  {name}")
    mean = sum(f[0] for f in found) / max(1, len(found))
    print(f"{len(found)} functions, mean {mean:.1f} lines")
    if a.over and found and found[0][0] > a.over:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
