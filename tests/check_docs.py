#!/usr/bin/python3
"""The repository's documents stand on their own: every relative link of README.md, docs/ and
examples/README.md points at a file or folder of the repository, no document refers outside it (the
team's ../shared notes), and every repository path a document names in backticks (examples/..., scripts/...,
docs/..., src/..., tests/..., bench/...) exists. Given the program, every `sigran test`, `shear` or `study`
command of a code block is run as written with --dry-run (its configuration read and
checked, nothing run or written).
Usage: check_docs.py SOURCE_DIR [SIGRAN_PROGRAM]"""

import pathlib
import re
import shlex
import subprocess
import sys
import tempfile

root = pathlib.Path(sys.argv[1]).resolve()
documents = [root / "README.md", root / "examples" / "README.md"] + sorted((root / "docs").rglob("*.md"))
link = re.compile(r"\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")
named = re.compile(r"`((?:examples|scripts|docs|src|tests|bench|python|results|apps)/[A-Za-z0-9_./-]+)`")
program = sys.argv[2] if len(sys.argv) > 2 else None
command = re.compile(r"^(?:build/release/)?sigran (test|shear|study) (.*)$")
problems = []
dry_runs = 0


def dry_run(rel, n, words):
    global dry_runs
    with tempfile.TemporaryDirectory() as out:
        args = [program] + words + ["--dry-run", "--out", out + "/run"]
        done = subprocess.run(args, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    dry_runs += 1
    if done.returncode != 0:
        problems.append("%s:%d: %s: %s" % (rel, n, " ".join(words), done.stderr.strip().splitlines()[-1:]))


for doc in documents:
    text = doc.read_text(encoding="utf-8")
    rel = doc.relative_to(root)
    fenced = False
    for n, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        code = fenced or line.startswith("    ")
        m = command.match(line.strip()) if code and program else None
        if m and "[--" not in line:  # a usage line's [options] are not a command
            words = shlex.split(m.group(2), comments=True)
            if "--out" in words:  # the check's own temporary run directory instead
                k = words.index("--out")
                del words[k:k + 2]
            dry_run(rel, n, [m.group(1)] + words)
        if re.search(r"\.\./shared|shared/(spec|seed|design|notes)", line):
            problems.append("%s:%d: refers outside the repository: %s" % (rel, n, line.strip()))
        for target in link.findall(line):
            if re.match(r"[a-z]+:", target):  # http:, mailto:
                continue
            if not (doc.parent / target).exists():
                problems.append("%s:%d: link to a missing file: %s" % (rel, n, target))
        for path in named.findall(line):
            path = path.rstrip(".")
            if any(c in path for c in "<>*") or "YYYY" in path:
                continue
            if not (root / path).exists() and not (doc.parent / path).exists():
                problems.append("%s:%d: names a missing path: %s" % (rel, n, path))
for p in problems:
    print(p)
print("%d documents, %d commands run with --dry-run, %d problems" % (len(documents), dry_runs, len(problems)))
sys.exit(1 if problems else 0)
