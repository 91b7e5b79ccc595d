#!/usr/bin/env python3
"""The shipped model zoo as a markdown table, from models/index.yaml (docs/models.md quotes it):
each model's rig, size, training data and licence, held-out set and index scores.

    scripts/zoo_table.py --markdown results/zoo.md
"""
import argparse
import os
import sys

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from script_provenance import write_markdown  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def table(index):
    rows = ["| model | rig | size | trained on | licence | held out | scores (index) |",
            "|---|---|---|---|---|---|---|"]
    for m in sorted(index["models"], key=lambda m: m["name"]):
        rig = m["rig"]
        scores = ", ".join(f"{k} {float(v):.4g}" for k, v in sorted(m.get("scores", {}).items()))
        rows.append(f"| `zoo:{m['name']}` | {rig['controllers']} controllers, D = {rig['pose_dim']} "
                    f"(`{rig['schema_hash']}`) | {m['bytes'] / 1e6:.2f} MB | {m['data']} | {m['licence']} | "
                    f"{m['held_out']} | {scores} |")
    total = sum(m["bytes"] for m in index["models"])
    rows.append("")
    rows.append(f"{len(index['models'])} models, {total / 1e6:.2f} MB in all; each model's training command, "
                "revision, sha256 and score command are in models/index.yaml.")
    return "\n".join(rows) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--index", default=os.path.join(ROOT, "models", "index.yaml"))
    ap.add_argument("--markdown", help="write the table with its provenance here (else print it)")
    args = ap.parse_args()
    with open(args.index) as f:
        text = table(yaml.safe_load(f))
    if args.markdown:
        write_markdown(args.markdown, "zoo_table.py", text, heading="The shipped model zoo")
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
