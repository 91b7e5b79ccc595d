#!/usr/bin/python3
"""Validation curves of an `ais run` table: did every variant converge in its step budget?

Reads runs/<experiment>/<scale>/<variant>/seed*/metrics.jsonl (the trainer's log), and writes
  - a PNG: the validation score (STL1, or LaFAN1 L2P for train.val_metric: lafan1_l2p) against the
    step, one panel per score, per variant, the mean over seeds with the seeds' range;
  - a markdown table: per variant, the mean over seeds of the validation score at 50 %, 75 % and
    100 % of the steps, the best, and the last quarter's gain, (val@75% - best) / val@75%. A gain of
    a few per cent or less says that more steps at this learning-rate schedule would change little.

  scripts/val_curves.py runs/table_a_heads/medium --png results/table_a_heads-medium-val_curves.png \
      --markdown results/table_a_heads-medium-val_curves.md
"""
import argparse
import json
import pathlib
import statistics

from script_provenance import provenance


# The trainer's validation scores (train.val_metric): STL1 on the keyframe sets, or the LaFAN1 L2P
# (the mean over gaps) of clips held out of the training subjects.
VALIDATION_KEYS = ("val_stl1", "val_lafan1_l2p")


def read_curve(metrics):
    """(key, [(step, score)]) of one run's metrics.jsonl in step order; key is the validation score
    it logged (VALIDATION_KEYS), None when it logged none."""
    key, points = None, []
    for line in metrics.read_text().splitlines():
        record = json.loads(line)
        for k in VALIDATION_KEYS:
            if k in record:
                key = k
                points.append((int(record["step"]), float(record[k])))
    return key, sorted(points)


def value_at(curve, fraction):
    """The validation score at the first evaluation at or after `fraction` of the last step."""
    last = curve[-1][0]
    return next(v for s, v in curve if s >= fraction * last)


def read_runs(root, keys=None):
    """{variant: {seed dir: curve}} for every run under root that logged validations; `keys`, when
    given, receives {variant: its validation key}."""
    runs = {}
    for metrics in sorted(root.glob("*/seed*/metrics.jsonl")):
        key, curve = read_curve(metrics)
        if curve:
            runs.setdefault(metrics.parent.parent.name, {})[metrics.parent.name] = curve
            if keys is not None:
                keys[metrics.parent.parent.name] = key
    if not runs:
        raise SystemExit(f"{root}: no run with validation scores (metrics.jsonl with "
                         f"{' or '.join(VALIDATION_KEYS)})")
    return runs


def trained_at(root):
    """The revisions named in the runs' provenance.json (the code that trained them)."""
    revisions = set()
    for path in root.glob("*/seed*/provenance.json"):
        revisions.add(json.loads(path.read_text()).get("git_revision", "unknown"))
    return sorted(revisions)


def summary_rows(runs):
    rows = []
    for variant, seeds in runs.items():
        curves = list(seeds.values())
        mean = lambda f: statistics.fmean(f(c) for c in curves)
        half, three_q = mean(lambda c: value_at(c, 0.5)), mean(lambda c: value_at(c, 0.75))
        final, best = mean(lambda c: c[-1][1]), mean(lambda c: min(v for _, v in c))
        best_step = statistics.fmean(min(c, key=lambda p: p[1])[0] for c in curves)
        gain = (three_q - best) / three_q if three_q else 0.0
        rows.append((variant, len(curves), curves[0][-1][0], half, three_q, final, best, best_step, gain))
    return rows


def plot(runs, png, title, keys=None):
    """One panel per validation score; each variant in the panel of its own score."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = keys or {}
    panels = sorted({keys.get(v, "val_stl1") for v in runs})
    fig, axes = plt.subplots(1, len(panels), figsize=(8 * len(panels), 5), squeeze=False)
    for variant, seeds in runs.items():
        panel = panels.index(keys.get(variant, "val_stl1"))
        ax = axes[0][panel]
        curves = list(seeds.values())
        steps = [s for s, _ in curves[0]]
        n = min(len(c) for c in curves)
        values = [[c[i][1] for c in curves] for i in range(n)]
        ax.plot(steps[:n], [statistics.fmean(v) for v in values], label=variant)
        ax.fill_between(steps[:n], [min(v) for v in values], [max(v) for v in values], alpha=0.2)
    for ax, key in zip(axes[0], panels):
        ax.set_xlabel("step")
        ax.set_ylabel(f"{key} (mean over seeds, band: range)")
        ax.set_yscale("log")
        ax.set_title(title)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", help="runs/<experiment>/<scale>, the folder `ais run` trained into")
    parser.add_argument("--png", help="write the curves here")
    parser.add_argument("--markdown", help="write the table with its provenance here")
    args = parser.parse_args()
    # Read before the PNG is written: rewriting a tracked PNG would make the tree dirty.
    written_by = provenance("val_curves.py")
    root = pathlib.Path(args.runs)
    keys = {}
    runs = read_runs(root, keys)
    lines = [f"Validation scores of the runs under `{args.runs}` (trained at {', '.join(trained_at(root))}); "
             "each figure is the mean over seeds. Last-quarter gain: (val@75% - best) / val@75%.", "",
             "| variant | validation | seeds | steps | val@50% | val@75% | final | best | best at step | "
             "last-quarter gain |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for variant, seeds, steps, half, three_q, final, best, best_step, gain in summary_rows(runs):
        score = keys[variant].removeprefix("val_")
        lines.append(f"| {variant} | {score} | {seeds} | {steps} | {half:.3f} | {three_q:.3f} | {final:.3f} | "
                     f"{best:.3f} | {best_step:.0f} | {100 * gain:.1f} % |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.png:
        plot(runs, args.png, args.runs, keys)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(written_by + "\n" + table)


if __name__ == "__main__":
    main()
