#!/usr/bin/python3
"""How much of a dataset's in-betweens interpolation between the keys can reach at all.

For every held-out sequence and evaluation set (Algo = DBA keys, Rand, Prod = true block keys) of a
run config, prints the STL1 of
  - linear: p_prev + w_t (p_next - p_prev), the fixed interpolation;
  - ceiling: the best per-frame, per-dimension interpolation between the surrounding keys,
    alpha* = clamp((p_gt - p_prev) / (p_next - p_prev), 0, 1) -- the best that the AIS layer's
    interpolation path (or interp-only) could ever do, knowing the ground truth;
and the share of in-between frame-dimensions that lie outside [min(p_prev, p_next), max(...)]
(breakdowns, overshoots, anticipations: what only a synthesis path can reach).

  PYTHONPATH=build/python scripts/interp_ceiling.py experiments/table_a_heads.yaml scale=medium \
      [--markdown results/interp_ceiling-medium.md]

If the ceiling's STL1 is close to 0, the data has no motion outside the keys' range and a
synthesis path cannot help: the paper's reason for the AIS layer is absent from that data.
"""
import argparse

import torch

import aislib
from script_provenance import write_markdown


def interpolation_ceiling(gt, keys):
    """gt [N, D] normalised; keys sorted frame indices. Returns (linear, ceiling, outside share)."""
    batch = aislib.rig.make_masked_batch(gt.unsqueeze(0), keys=[keys])
    prev, nxt, w = batch.p_prev[0], batch.p_next[0], batch.w[0].unsqueeze(-1)
    span = nxt - prev
    linear = prev + w * span
    safe = torch.where(span.abs() > 1e-12, span, torch.ones_like(span))
    alpha = torch.where(span.abs() > 1e-12, ((gt - prev) / safe).clamp(0, 1), torch.zeros_like(span))
    ceiling = prev + alpha * span
    between = ~batch.keymask[0]
    lo, hi = torch.minimum(prev, nxt), torch.maximum(prev, nxt)
    outside = ((gt < lo - 1e-6) | (gt > hi + 1e-6))[between]
    share = outside.float().mean().item() if outside.numel() else 0.0
    s = lambda p: aislib.eval.stl1(p.unsqueeze(0), gt.unsqueeze(0), keys=[keys]).item()
    return s(linear), s(ceiling), share, int(between.sum().item())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", help="experiments/NAME.yaml")
    parser.add_argument("overrides", nargs="*", help="scale=NAME and key=value overrides")
    parser.add_argument("--markdown", help="write the table with its provenance")
    args = parser.parse_args()
    markdown = args.markdown
    torch.set_num_threads(1)
    path, overrides = args.experiment, args.overrides
    # The data and evaluation sections are the same for every variant of the table files.
    _, config = aislib.train.experiment_runs(path, overrides)[0]
    data = aislib.train.load_training_data(config)
    lines = [f"{len(data.test)} held-out clips of `{path} {' '.join(overrides)}`; STL1 is the mean over "
             "sequences, on the normalised pose, over the in-between frames.", "",
             "| set | sequences | frames | linear STL1 | ceiling STL1 | ceiling / linear | outside the keys' range |",
             "|---|---|---|---|---|---|---|"]
    for s in aislib.train.build_eval_sets(config, data):
        lin = ceil = frames = 0.0
        outside = 0.0
        n = 0
        for seq in s.sequences:
            l, c, share, between = interpolation_ceiling(seq.pose, seq.keys)
            lin += l
            ceil += c
            outside += share * between
            frames += seq.pose.shape[0]
            n += between
        k = len(s.sequences)
        lines.append(f"| {s.name} | {k} | {int(frames)} | {lin / k:.4f} | {ceil / k:.4f} | "
                     f"{ceil / max(lin, 1e-12):.3f} | {outside / max(n, 1):.1%} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if markdown:
        write_markdown(markdown, "interp_ceiling.py", text, heading="interpolation ceiling")


if __name__ == "__main__":
    main()
