#!/usr/bin/env python3
"""Writes the fuzz seeds taken from the docs: every ```toml block of README.md and docs/*.md
into fuzz/seeds/scenario/ or fuzz/seeds/sweep/ (a block with a `base =` line is a sweep
description), named after the file and the block's line. The built-in scenarios (scenarios/),
sweeps (sweeps/) and examples/ are seeds as they are (docs/fuzzing.md); run this again when
the docs change."""
import pathlib
import re

root = pathlib.Path(__file__).resolve().parent.parent
out = {k: root / "fuzz" / "seeds" / k for k in ("scenario", "sweep")}
for d in out.values():
    d.mkdir(parents=True, exist_ok=True)
    for f in d.glob("doc-*.toml"):
        f.unlink()
docs = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
n = 0
for doc in docs:
    lines = doc.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```toml":
            start = i + 1
            j = start
            while j < len(lines) and lines[j].strip() != "```":
                j += 1
            block = "\n".join(lines[start:j]) + "\n"
            kind = "sweep" if re.search(r"^base\s*=", block, re.M) else "scenario"
            (out[kind] / f"doc-{doc.stem}-{start + 1}.toml").write_text(block)
            n += 1
            i = j
        i += 1
print(f"{n} TOML blocks from {len(docs)} documents")
