#!/usr/bin/env python3
"""Per fold of a leave-one-action-out experiment (experiments/quaternius_loao.yaml): a row's Prod
STL1 (the mean over its seeds), the spline's, Blender's AUTO_CLAMPED rule's (spline_blender) and
SLERP's on the same fold's test set (scored with that run's own normaliser, as the row was), and
the step of each seed's best checkpoint; then the row's mean difference against `--against` (a
baseline of those three) over the folds, with a bootstrap 95 % interval over folds.

    PYTHONPATH=build/python /usr/bin/python3 scripts/loao_folds.py runs/quaternius_loao/quick spline_prod \
        --markdown results/quaternius_loao-quick-spline_prod-folds.md
"""
import argparse
import json
import pathlib
import random
import statistics

import aislib
from script_provenance import write_markdown


def best_step(run):
    records = [json.loads(l) for l in (run / "metrics.jsonl").read_text().splitlines() if '"val_' in l]
    key = next(k for k in records[0] if k.startswith("val_") and not k.startswith("val_lafan1_l2p_gap"))
    return min(records, key=lambda r: r[key])["step"]


BASELINES = ("spline", "spline_blender", "slerp")


def fold_rows(root, row, set_name="prod"):
    """[(fold, row mean, {baseline: STL1}, best steps, validation clips)] for every ROW@FOLD."""
    out = []
    for variant in sorted(root.glob(f"{row}@*")):
        runs = sorted(p for p in variant.glob("seed*") if (p / "eval.json").exists())
        if not runs:
            continue
        cfg = aislib.train.run_config(str(runs[0] / "config.yaml"))
        data = aislib.train.load_training_data(cfg)
        sets = {s.name: s for s in aislib.train.build_eval_sets(cfg, data)}
        seqs = sets[set_name].sequences
        score = lambda b: aislib.eval.evaluate_sequences(seqs, aislib.eval.baseline(b), data.schema)["stl1"]
        mean = statistics.mean(json.loads((r / "eval.json").read_text())[set_name]["stl1"] for r in runs)
        out.append((variant.name.split("@", 1)[1], mean, {b: score(b) for b in BASELINES},
                    [best_step(r) for r in runs], len(data.val)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", help="the experiment's runs folder at one scale")
    ap.add_argument("row", help="the row, without @FOLD")
    ap.add_argument("--set", default="prod")
    ap.add_argument("--against", default="spline", choices=BASELINES,
                    help="the baseline of the difference column and interval")
    ap.add_argument("--markdown")
    args = ap.parse_args()
    aislib.set_log_level("error")
    rows = fold_rows(pathlib.Path(args.runs), args.row, args.set)
    base = args.against
    lines = [f"| fold | {args.row} | " + " | ".join(BASELINES) + f" | {args.row} − {base} | best step per seed | "
             "validation clips |", "|---|---|" + "---|" * len(BASELINES) + "---|---|---|"]
    for fold, mean, scores, steps, val in rows:
        lines.append(f"| {fold} | {mean:.3f} | " + " | ".join(f"{scores[b]:.3f}" for b in BASELINES) +
                     f" | {mean - scores[base]:+.3f} | {', '.join(map(str, steps))} | {val} |")
    diffs = [r[1] - r[2][base] for r in rows]
    rng = random.Random(0)
    boot = sorted(statistics.mean(rng.choices(diffs, k=len(diffs))) for _ in range(10000))
    wins = sum(1 for d in diffs if d < 0)
    lines.append(f"\n{args.set} STL1 of `{args.row}` (mean over seeds) against the classical baselines on "
                 f"each fold's test set; mean over folds {statistics.mean(r[1] for r in rows):.3f}, "
                 + ", ".join(f"{b} {statistics.mean(r[2][b] for r in rows):.3f}" for b in BASELINES)
                 + f"; below {base} on {wins} of {len(rows)} folds. Mean difference against {base} "
                 f"{statistics.mean(diffs):+.4f}, bootstrap 95 % interval over the folds "
                 f"[{boot[249]:+.4f}, {boot[9749]:+.4f}].")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown:
        write_markdown(args.markdown, "loao_folds.py", text)


if __name__ == "__main__":
    main()
