#!/usr/bin/env python3
"""The project stands on its own: no tracked text file names a path outside the repository (the
parent's shared folder, absolute paths of a development machine). Usage: no_outside_paths.py SRC"""
import os
import re
import sys

src = sys.argv[1]
pattern = re.compile(r"\.\./shared\b|(?<![\w.])/work/|/home/\w+|/Users/\w+")
skip_dirs = {".git", "node_modules"}
bad = []
for root, dirs, files in os.walk(src):
    dirs[:] = [d for d in dirs if d not in skip_dirs and not d.startswith("build")]
    for f in files:
        p = os.path.join(root, f)
        if os.path.abspath(p) == os.path.abspath(__file__):
            continue
        try:
            text = open(p, encoding="utf-8").read()
        except (UnicodeDecodeError, OSError):
            continue  # binary
        for n, line in enumerate(text.splitlines(), 1):
            if pattern.search(line):
                bad.append(f"{os.path.relpath(p, src)}:{n}: {line.strip()[:120]}")
for b in bad:
    print(b)
print(f"{len(bad)} line(s) name a path outside the repository")
sys.exit(1 if bad else 0)
