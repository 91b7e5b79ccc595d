#!/usr/bin/python3
"""LaFAN1 L2P as a ratio to Interp, beside the published systems' ratios to theirs.

Our subset of LaFAN1 (27 of the 77 clips, 376 of the 2,232 test windows) gives other absolute
figures than the full benchmark, so the comparison with published systems is by the ratio to the
benchmark's Interp baseline, each on its own test set: ours from an `ais run` results CSV (each
row's mean over seeds divided by the `slerp` row, the benchmark's Interp, of the same file), the
published ones from their papers' tables on the full test set (../shared/reference/systems.md).

  scripts/lafan1_ratios.py results/lafan1-medium.csv --markdown results/lafan1-medium-ratios.md
"""
import argparse
import csv
import pathlib

from script_provenance import write_markdown

GAPS = (5, 15, 30, 45)

# L2P at gaps 5/15/30/45 on the full test set (None: not published), from systems.md.
OFFICIAL_INTERP = (0.373, 1.249, 2.316, 3.447)  # Harvey et al. 2020, table 1
PUBLISHED = {
    "Zero-V (Harvey et al. 2020)": (1.523, 3.694, 6.600, 9.329),
    "Δ-Interpolator (Oreshkin et al. 2022)": (0.129, 0.467, 0.995, None),
    "Qin et al. 2022, two-stage Transformers": (0.105, 0.394, 0.895, 1.678),
    "RMIB (Harvey et al. 2020)": (0.23, 0.65, 1.28, None),
}
# Issue 18's acceptance at medium scale: the L2P ratio to Interp, as the mean of 3 seeds.
TARGET = (0.80, 0.80, 0.85, 0.90)


def read_l2p(path):
    """{model: ([mean per gap], [std per gap], seeds)} of a results CSV's LaFAN1 L2P rows."""
    rows = [line for line in pathlib.Path(path).read_text().splitlines() if not line.startswith("#")]
    out = {}
    for r in csv.DictReader(rows):
        if r["metric"] != "l2p" or not r["set"].startswith("lafan1_gap"):
            continue
        gap = int(r["set"].removeprefix("lafan1_gap"))
        if gap not in GAPS:
            continue
        means, stds, _ = out.setdefault(r["model"], ([None] * 4, [None] * 4, int(r["seeds"])))
        means[GAPS.index(gap)] = float(r["mean"])
        stds[GAPS.index(gap)] = float(r["std"])
    if "slerp" not in out:
        raise SystemExit(f"{path}: no slerp row (the benchmark's Interp) to divide by")
    return out


def ratios(values, interp):
    return [None if v is None else v / i for v, i in zip(values, interp)]


def fmt(values):
    return " | ".join("–" if v is None else f"{v:.2f}" for v in values)


def table(path):
    l2p = read_l2p(path)
    interp = l2p["slerp"][0]
    lines = ["| model | test set | L2P / Interp, gap 5 | 15 | 30 | 45 |", "|---|---|---|---|---|---|"]
    for model, (means, _, seeds) in l2p.items():
        if model == "slerp":
            continue
        runs = f"mean of {seeds} seeds" if seeds > 1 else "1 run"
        lines.append(f"| {model} ({runs}) | ours | "
                     f"{fmt(ratios(means, interp))} |")
    for system, values in PUBLISHED.items():
        lines.append(f"| {system} | full | {fmt(ratios(values, OFFICIAL_INTERP))} |")
    lines.append(f"| issue 18's target at medium | ours | {fmt(TARGET)} |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", help="an `ais run` results CSV with LaFAN1 rows and the slerp baseline")
    parser.add_argument("--markdown", help="write the table with its provenance here")
    args = parser.parse_args()
    text = (f"L2P ratios to Interp: ours from `{args.csv}`, the published systems' from their papers "
            "(full test set).\n\n" + table(args.csv))
    print(text)
    if args.markdown:
        write_markdown(args.markdown, "lafan1_ratios.py", text)


if __name__ == "__main__":
    main()
