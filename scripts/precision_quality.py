#!/usr/bin/env python3
"""fp32 against bf16 training (issue 23): the scores of two `ais run` sweeps of one experiment that
differ only in train.precision, seed by seed, and whether each bf16 score lies within the fp32
seeds' spread.

    scripts/precision_quality.py --fp32 runs/precision/fp32/lafan1/quick \
        --bf16 runs/precision/bf16/lafan1/quick --out results/precision_quality_lafan1-3seeds.md

Each folder holds VARIANT/seedN/{eval.json,provenance.json,meta.json}, as `ais run` writes them.
A score is *within* when the bf16 seeds' mean lies in [min, max] of the fp32 seeds' values; the
table also gives the difference of the means over its standard error (Welch), so that a mean just
outside a narrow range can be told from a real shift.

`--seeds-a` / `--seeds-b` keep only some seeds of each folder, and `--labels` names the two
sides: the same rule applied to two disjoint sets of fp32 seeds (the same folder twice) shows how
often it fails when nothing but the seed differs. The last line gives the same by calculation: the
chance that a mean of n_b seeds falls outside the range of n_a when nothing differs:

    scripts/precision_quality.py --fp32 runs/precision6/fp32/lafan1/quick \
        --bf16 runs/precision6/fp32/lafan1/quick --seeds-a 0,1,2 --seeds-b 3,4,5 \
        --labels "fp32 seeds 0-2,fp32 seeds 3-5" --out ...
"""
import argparse
import json
import math
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from script_provenance import write_markdown  # noqa: E402


def scores(eval_json):
    """{(set, metric): value} of one run's eval.json: STL1/NPSS per keyframe set, and
    L2P/L2Q/NPSS per LaFAN1 gap."""
    out = {}
    for name, value in eval_json.items():
        if name == "lafan1":
            for g in value:
                for m in ("l2p", "l2q", "npss"):
                    out[(f"gap {g['gap']}", m)] = g[m]
        elif isinstance(value, dict) and "stl1" in value:
            out[(name, "stl1")] = value["stl1"]
    return out


def read_sweep(root, seeds=None):
    """{variant: [(seed, scores, train seconds, precision)]}, only the seeds in `seeds` if given."""
    sweep = {}
    keep = None if seeds is None else {f"seed{s}" for s in seeds}
    for variant in sorted(os.listdir(root)):
        vdir = os.path.join(root, variant)
        if not os.path.isdir(vdir):
            continue
        for seed_dir in sorted(os.listdir(vdir)):
            if keep is not None and seed_dir not in keep:
                continue
            run = os.path.join(vdir, seed_dir)
            path = os.path.join(run, "eval.json")
            if not os.path.exists(path):
                continue
            with open(path) as f:
                ev = json.load(f)
            seconds, precision = float("nan"), "?"
            if os.path.exists(os.path.join(run, "provenance.json")):
                with open(os.path.join(run, "provenance.json")) as f:
                    seconds = json.load(f).get("train_wall_seconds", float("nan"))
            if os.path.exists(os.path.join(run, "meta.json")):
                with open(os.path.join(run, "meta.json")) as f:
                    precision = json.load(f).get("precision", "fp32 (not recorded)")
            sweep.setdefault(variant, []).append((seed_dir, scores(ev), seconds, precision))
    return sweep


def outside_by_chance(n_a, n_b, steps=4000):
    """P(the mean of n_b draws lies outside [min, max] of n_a draws) when all come from one normal
    distribution: 1 - integral of the mean's density times P(min <= y <= max)."""
    phi = lambda x: 0.5 * (1 + math.erf(x / math.sqrt(2)))
    sd = 1 / math.sqrt(n_b)
    lo, hi = -8 * sd, 8 * sd
    h = (hi - lo) / steps
    inside = 0.0
    for i in range(steps + 1):
        y = lo + i * h
        w = (0.5 if i in (0, steps) else 1.0) * h
        density = math.exp(-0.5 * (y / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
        inside += w * density * (1 - phi(y) ** n_a - (1 - phi(y)) ** n_a)
    return 1 - inside


def fmt(v):
    return f"{v:.4f}" if abs(v) < 1 else f"{v:.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fp32", required=True, help="the fp32 sweep's EXPERIMENT/SCALE run folder")
    ap.add_argument("--bf16", required=True, help="the bf16 sweep's EXPERIMENT/SCALE run folder")
    ap.add_argument("--out", required=True, help="markdown file to write")
    ap.add_argument("--title", default="fp32 against bf16 training")
    ap.add_argument("--seeds-a", help="comma-separated seeds of --fp32 to keep (default: all)")
    ap.add_argument("--seeds-b", help="comma-separated seeds of --bf16 to keep (default: all)")
    ap.add_argument("--labels", default="fp32,bf16", help="names of the two sides, comma-separated")
    a = ap.parse_args()
    la, lb = a.labels.split(",")
    split = lambda s: None if s is None else [int(x) for x in s.split(",")]
    fp32, bf16 = read_sweep(a.fp32, split(a.seeds_a)), read_sweep(a.bf16, split(a.seeds_b))
    variants = [v for v in fp32 if v in bf16]
    if not variants:
        sys.exit(f"no variant has finished runs in both {a.fp32} and {a.bf16}")

    lines = [f"{la} runs: `{a.fp32}`" + (f" (seeds {a.seeds_a})" if a.seeds_a else "")
             + f"; {lb} runs: `{a.bf16}`" + (f" (seeds {a.seeds_b})" if a.seeds_b else "") + ".", "",
             f"| variant | set | metric | {la} mean ± std | {la} range | {lb} mean ± std | {lb} − {la} | ({lb} − {la}) / se | within the {la} range |",
             "|---|---|---|---|---|---|---|---|---|"]
    within = total = 0
    outside = []
    per_metric = {}  # metric -> [within, total]
    for v in variants:
        keys = sorted(set.intersection(*(set(r[1]) for r in fp32[v] + bf16[v])),
                      key=lambda k: (k[0], k[1]))
        for k in keys:
            x = [r[1][k] for r in fp32[v]]
            y = [r[1][k] for r in bf16[v]]
            mx, my = statistics.mean(x), statistics.mean(y)
            sx = statistics.stdev(x) if len(x) > 1 else 0.0
            sy = statistics.stdev(y) if len(y) > 1 else 0.0
            se = math.sqrt(sx * sx / len(x) + sy * sy / len(y))
            z = (my - mx) / se if se > 0 else float("inf") if my != mx else 0.0
            ok = min(x) <= my <= max(x)
            within += ok
            total += 1
            per_metric.setdefault(k[1], [0, 0])
            per_metric[k[1]][0] += ok
            per_metric[k[1]][1] += 1
            if not ok:
                outside.append(f"{v} {k[0]} {k[1]}")
            lines.append(f"| {v} | {k[0]} | {k[1].upper()} | {fmt(mx)} ± {fmt(sx)} | "
                         f"{fmt(min(x))} – {fmt(max(x))} | {fmt(my)} ± {fmt(sy)} | {my - mx:+.4f} | "
                         f"{z:+.2f} | {'yes' if ok else '**no**'} |")
    lines += ["", f"| variant | seeds {la} / {lb} | precision recorded (meta.json) | training s per run, {la} | {lb} | {la} / {lb} |",
              "|---|---|---|---|---|---|"]
    for v in variants:
        tx = statistics.mean(r[2] for r in fp32[v])
        ty = statistics.mean(r[2] for r in bf16[v])
        precisions = "/".join(sorted({r[3] for r in fp32[v]})) + " ; " + "/".join(sorted({r[3] for r in bf16[v]}))
        lines.append(f"| {v} | {len(fp32[v])} / {len(bf16[v])} | {precisions} | {tx:.1f} | {ty:.1f} | {tx / ty:.2f}x |")
    lines += ["", f"**{within} of {total}** {lb} means lie within the {la} range"
              + (f"; outside: {', '.join(outside)}." if outside else "."),
              "", "By metric: " + "; ".join(f"{m.upper()} {w} of {t}" for m, (w, t) in sorted(per_metric.items())) + "."]
    n_a, n_b = len(fp32[variants[0]]), len(bf16[variants[0]])
    if n_a > 1 and all(len(fp32[v]) == n_a and len(bf16[v]) == n_b for v in variants):
        p = outside_by_chance(n_a, n_b)
        k = max(t for _, t in per_metric.values())
        lines += ["", f"If both sides' seeds came from one normal distribution, the mean of {n_b} seeds would lie "
                  f"outside the range of {n_a} in {100 * p:.0f} % of cells, and all {k} cells of one metric would lie "
                  f"inside with probability {100 * (1 - p) ** k:.1f} % were the cells independent."]
    write_markdown(a.out, "precision_quality.py", "\n".join(lines) + "\n", heading=a.title)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
