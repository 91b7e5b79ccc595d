"""The provenance block that the analysis scripts write above their markdown tables (the same
fields as `ais run`'s results files: the command, the git revision, the machine)."""
import os
import platform
import shlex
import subprocess
import sys


def provenance(script):
    """`script` is the file name under scripts/; the command line is this process's."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    git = lambda *a: subprocess.run(["git", "-C", root, *a], capture_output=True, text=True).stdout.strip()
    rev = git("rev-parse", "HEAD") or "unknown"
    if git("status", "--porcelain", "--untracked-files=no"):
        rev += "-dirty"
    return (f"- written by: `scripts/{script} {shlex.join(sys.argv[1:])}`\n- revision: {rev}\n"
            f"- machine: {os.cpu_count()} cores, host {platform.node()}\n")


def write_markdown(path, script, text, heading=None):
    """Writes `path`: an optional `### heading` with the do-not-edit marker, the provenance, a blank
    line, then `text`. The revision is read before the file is opened: truncating a tracked file
    first would make every rewrite record -dirty."""
    written_by = provenance(script)
    head = (f"### {heading}\n\n<!-- written by scripts/{script}: do not edit by hand -->\n"
            if heading else "")
    with open(path, "w") as f:
        f.write(head + written_by + "\n" + text)
