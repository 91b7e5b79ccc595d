#!/usr/bin/python3
"""What a trained head does on a run's held-out sets: the alpha/beta diagnostics.

For each run directory (one with best.ckpt and config.yaml) and evaluation set, prints
  - alpha and beta quantiles over the in-between frame-dimensions;
  - the share of pose dimensions whose alpha does not vary over the frames (std < 1e-3): a
    constant alpha means the alpha MLP's hidden units are all inactive (dead ReLUs), so every
    in-between frame gets the same blend of the previous and next keypose;
  - the model's and linear interpolation's L1 per in-between frame, by the gap between the keys.

  PYTHONPATH=build/python scripts/head_stats.py runs/table_b_schedules/quick/random_0.8/seed0 ...

--markdown FILE writes the tables with the command and the git revision.
"""
import argparse
import collections
import json
import os
import sys

import torch

import aislib
from script_provenance import write_markdown

GAPS = [(2, 4), (5, 9), (10, 19), (20, 39), (40, 10**9)]


def gap_label(lo, hi):
    return f"{lo}+" if hi >= 10**9 else f"{lo}-{hi}"


def head_stats(run, set_name):
    model = aislib.load_checkpoint(os.path.join(run, "best.ckpt"))
    model.eval()
    cfg = aislib.train.run_config(os.path.join(run, "config.yaml"))
    data = aislib.train.load_training_data(cfg)
    sets = {s.name: s for s in aislib.train.build_eval_sets(cfg, data)}
    if set_name not in sets:
        return None
    seqs = sets[set_name].sequences
    batch = aislib.train.collate([s.pose for s in seqs], [list(s.keys) for s in seqs])
    masked = batch.masked
    with torch.no_grad():
        out = model.forward_batch(masked)
    between = (~masked.keymask) & masked.valid
    row = {"run": run, "set": set_name}
    # Where the run comes from: ais run writes provenance.json into each run it trains.
    prov_path = os.path.join(run, "provenance.json")
    if os.path.exists(prov_path):
        with open(prov_path) as f:
            prov = json.load(f)
        row["trained"] = f"{prov.get('git_revision', '?')[:10]}: `{prov.get('command', '?')}`"
    q = torch.tensor([0.01, 0.5, 0.99])
    for name in ("alpha", "beta"):
        t = getattr(out, name)
        if t is None:
            continue
        v = t[between]
        row[name] = torch.quantile(v.flatten()[:: max(1, v.numel() // 200000)], q).tolist()
        if name == "alpha":
            row["constant_alpha"] = (v.std(0) < 1e-3).float().mean().item()
    eval_path = os.path.join(run, "eval.json")
    if os.path.exists(eval_path):
        with open(eval_path) as f:
            row["stl1"] = json.load(f).get(set_name, {}).get("stl1")
    err_model = (out.p_pred - batch.target).abs().sum(-1)
    err_linear = (aislib.eval.linear(masked) - batch.target).abs().sum(-1)
    bins = collections.defaultdict(lambda: [0.0, 0.0, 0])
    for i in range(masked.keymask.shape[0]):
        keys = torch.nonzero(masked.keymask[i]).flatten().tolist()
        for a, c in zip(keys, keys[1:]):
            if c - a < 2:
                continue
            for lo, hi in GAPS:
                if lo <= c - a <= hi:
                    b = bins[gap_label(lo, hi)]
                    b[0] += err_model[i, a + 1 : c].sum().item()
                    b[1] += err_linear[i, a + 1 : c].sum().item()
                    b[2] += c - a - 1
    row["gaps"] = {k: (m / n, l / n, n) for k, (m, l, n) in bins.items()}
    return row


def fmt_q(values):
    return " / ".join(f"{x:.3f}" for x in values) if values else "–"


def short(run):
    """The run's last three path parts (experiment scale variant seed -> variant/seedN)."""
    return "/".join(os.path.normpath(run).split(os.sep)[-2:])


def markdown(rows):
    lines = ["Runs (revision they were trained at, and their command):", ""]
    for r in rows:
        if r["set"] == rows[0]["set"]:
            lines.append(f"- {short(r['run'])}: {r.get('trained', 'no provenance.json')}")
    lines += ["", "| run | set | STL1 (eval.json) | alpha 1/50/99 % | beta 1/50/99 % | constant-alpha dims |",
              "|---|---|---|---|---|---|"]
    for r in rows:
        const = f"{100 * r['constant_alpha']:.0f} %" if "constant_alpha" in r else "–"
        stl1 = f"{r['stl1']:.3f}" if r.get("stl1") is not None else "–"
        lines.append(f"| {short(r['run'])} | {r['set']} | {stl1} | {fmt_q(r.get('alpha'))} | {fmt_q(r.get('beta'))} | {const} |")
    lines += ["", "L1 per in-between frame (normalised pose space), model / linear interpolation, by gap:", "",
              "| run | set | " + " | ".join(f"gap {gap_label(lo, hi)}" for lo, hi in GAPS) + " |",
              "|---|---|" + "---|" * len(GAPS)]
    for r in rows:
        cells = []
        for lo, hi in GAPS:
            g = r["gaps"].get(gap_label(lo, hi))
            cells.append(f"{g[0]:.3f} / {g[1]:.3f} ({g[2]})" if g else "–")
        lines.append(f"| {short(r['run'])} | {r['set']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories (best.ckpt, config.yaml)")
    parser.add_argument("--sets", default="algo", help="comma-separated: algo, rand, prod")
    parser.add_argument("--markdown", help="write the tables with their provenance")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = [r for run in args.runs for s in args.sets.split(",") if (r := head_stats(run, s))]
    text = markdown(rows)
    print(text)
    if args.markdown:
        write_markdown(args.markdown, "head_stats.py", text, heading="head statistics")


if __name__ == "__main__":
    main()
