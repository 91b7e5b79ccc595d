#!/usr/bin/env python3
"""Copies results files into the documentation pages that quote them.

A page quotes a results file between two markers:

    <!-- include results/lafan1-slerp.md -->
    ...the file's text, as the runner wrote it...
    <!-- end include -->

`scripts/sync_docs.py` rewrites every such block from its file; `--check` only reports the blocks
that differ (exit 1), which tests/python/test_docs_results.py runs. So a figure in docs/ is always
the one its runner wrote, with the command and the revision beside it.
"""
import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(<!-- include (\S+) -->\n)(.*?)(<!-- end include -->)", re.S)


def blocks(text):
    """(path, quoted text, span) of every include block of a page."""
    return [(m.group(2), m.group(3), m.span(3)) for m in BLOCK.finditer(text)]


def sync(page, check):
    text = page.read_text()
    out, last, stale = [], 0, []
    for path, quoted, (start, end) in blocks(text):
        source = ROOT / path
        if not source.is_file():
            raise SystemExit(f"{page.relative_to(ROOT)}: quotes {path}, which does not exist")
        want = source.read_text()
        if quoted != want:
            stale.append(path)
        out += [text[last:start], want]
        last = end
    out.append(text[last:])
    if stale and not check:
        page.write_text("".join(out))
    return stale


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="report stale blocks, change nothing")
    args = parser.parse_args()
    stale = {}
    for page in sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]:
        if s := sync(page, args.check):
            stale[page.relative_to(ROOT)] = s
    for page, paths in stale.items():
        print(f"{page}: {'stale' if args.check else 'updated'}: {', '.join(paths)}")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
