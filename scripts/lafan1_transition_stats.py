#!/usr/bin/env python3
"""Why a learned LaFAN1 model loses to Zero-V on NPSS over long gaps: two diagnostics of its
transitions, per seed, as mean ± std over the seeds.

- **Smoothing.** The model's scores with its transition frames replaced by a centred moving
  average of width w (keyposes kept). If jitter caused the loss, smoothing would remove it.
- **Motion.** Over each transition's frames (normalised pose space): the summed variance of every
  pose number (the motion's power, linear trend included), and the mean |prediction − the straight
  line between the two keyposes that bound the transition|.
- **The truth's DC share.** NPSS compares the normalised power spectra (real part of the FFT,
  squared, DC included) of the global quaternions over the transition frames, each feature
  weighted by the truth's total power. The share of that weighted power at DC is the share a
  frozen pose (all its power at DC) gets right.

    scripts/lafan1_transition_stats.py --runs runs/table_sota/medium --variants citl@lafan1 \\
        ais_bilstm@lafan1 delta_interpolator@lafan1 --out results/table_sota-medium-lafan1_transitions.md
"""
import argparse
import glob
import os
import statistics
import sys

import torch
import torch.nn.functional as F

import aislib
from script_provenance import write_markdown

GAPS = (5, 15, 30, 45)


def smoothed(inner, width):
    """A predictor whose transition frames are smoothed by a moving average of `width` frames."""

    def predict(batch, schema=None):
        out = inner(batch, schema)
        if width <= 1:
            return out
        missing = batch.s0[..., -1:] > 0.5  # [B, N, 1]: the mask bit is 1 on missing frames
        x = F.pad(out.transpose(1, 2), (width // 2, width // 2), mode="replicate")
        kernel = torch.ones(out.size(-1), 1, width) / width
        average = F.conv1d(x, kernel, groups=out.size(-1)).transpose(1, 2)
        return torch.where(missing, average, out)

    predict.schema = inner.schema
    predict.normalizer = inner.normalizer
    return predict


def motion(inner, rows):
    """A predictor that records (gap, power, |pred - line|) of every transition into `rows`."""

    def predict(batch, schema=None):
        out = inner(batch, schema)
        missing = batch.s0[..., -1] > 0.5
        for b in range(out.size(0)):
            idx = missing[b].nonzero().flatten()
            n = idx.numel()
            seg = out[b, idx]
            a, z = out[b, idx[0] - 1], out[b, idx[-1] + 1]
            line = a + (z - a) * (torch.arange(1, n + 1, dtype=out.dtype).unsqueeze(1) / (n + 1))
            rows.append((n, seg.var(0).sum().item(), (seg - line).abs().mean().item()))
        return out

    predict.schema = inner.schema
    predict.normalizer = inner.normalizer
    return predict


def quat_mul(a, b):
    """Hamilton product of (w, x, y, z) quaternions [..., 4]."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def global_quats(local, parents):
    """[..., J, 4] local joint rotations -> global ones along the parent chain (parents[j] < j)."""
    out = [None] * len(parents)
    for j, p in enumerate(parents):
        out[j] = local[..., j, :] if p < 0 else quat_mul(out[p], local[..., j, :])
    return torch.stack(out, -2)


def dc_share(x):
    """x [B, T, D]: the share at DC of the power (real part of the FFT, squared, over T), summed
    over features weighted by their total power as NPSS weights them, then over the batch."""
    power = torch.fft.fft(x.double(), dim=1).real.square()  # [B, T, D]
    return (power[:, 0].sum() / power.sum()).item()


def mean_std(values, digits):
    if len(values) == 1:
        return f"{values[0]:.{digits}f}"
    return f"{statistics.mean(values):.{digits}f} ± {statistics.stdev(values):.{digits}f}"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", required=True, help="the experiment's runs folder (VARIANT/seedS/best.ckpt)")
    p.add_argument("--variants", nargs="+", required=True)
    p.add_argument("--widths", nargs="+", type=int, default=[1, 5, 9])
    p.add_argument("--lafan1", default=os.path.join(os.path.dirname(__file__), "../../shared/data/lafan1"))
    p.add_argument("--out", required=True)
    args = p.parse_args()
    bench = aislib.eval.load_lafan1(args.lafan1, gaps=list(GAPS))
    smooth_rows, motion_rows = [], []
    for variant in args.variants:
        ckpts = sorted(glob.glob(os.path.join(args.runs, variant, "seed*", "best.ckpt")))
        if not ckpts:
            sys.exit(f"no {args.runs}/{variant}/seed*/best.ckpt")
        scores = {w: {g: {"l2p": [], "npss": []} for g in GAPS} for w in args.widths}
        stats = {g: {"power": [], "line": []} for g in GAPS}
        for ckpt in ckpts:
            inner = aislib.eval.Predictor(ckpt)
            rows = []
            for w in args.widths:
                # The unsmoothed pass also records the motion (motion() returns the output as is).
                predict = motion(inner, rows) if w <= 1 else smoothed(inner, w)
                for r in aislib.eval.evaluate_lafan1(bench, predict):
                    scores[w][r["gap"]]["l2p"].append(r["l2p"])
                    scores[w][r["gap"]]["npss"].append(r["npss"])
            if not rows:  # no unsmoothed width asked for
                aislib.eval.evaluate_lafan1(bench, motion(inner, rows))
            for g in GAPS:
                sel = [x for x in rows if x[0] == g]
                stats[g]["power"].append(sum(x[1] for x in sel) / len(sel))
                stats[g]["line"].append(sum(x[2] for x in sel) / len(sel))
        for w in args.widths:
            cells = [mean_std(scores[w][g]["l2p"], 3) for g in GAPS] + [mean_std(scores[w][g]["npss"], 4) for g in GAPS]
            smooth_rows.append(f"| {variant} | {w if w > 1 else 'none'} | " + " | ".join(cells) + " |")
        cells = [mean_std(stats[g]["power"], 2) for g in GAPS] + [mean_std(stats[g]["line"], 3) for g in GAPS]
        motion_rows.append(f"| {variant} | {len(ckpts)} | " + " | ".join(cells) + " |")
    truth = global_quats(bench.test_local_quats, list(bench.parents))  # [W, T, J, 4]
    context = 10
    shares = [dc_share(truth[:, context:context + g].flatten(2)) for g in GAPS]
    gaps = " | ".join(f"L2P {g}" for g in GAPS) + " | " + " | ".join(f"NPSS {g}" for g in GAPS)
    text = (f"Checkpoints: `{args.runs}/VARIANT/seed*/best.ckpt`; 376 subject-5 windows per gap.\n\n"
            "#### Transition frames smoothed by a centred moving average (keyposes kept)\n\n"
            f"| Model | width | {gaps} |\n|---|---|" + "---|" * (2 * len(GAPS)) + "\n" + "\n".join(smooth_rows) + "\n\n"
            "#### Motion in the transition (normalised pose space)\n\n"
            "Power: the summed variance over the transition's frames of every pose number. Off the line: "
            "the mean |prediction − the straight line between the two bounding keyposes|.\n\n"
            "| Model | seeds | " + " | ".join(f"power {g}" for g in GAPS) + " | "
            + " | ".join(f"off the line {g}" for g in GAPS) + " |\n|---|---|" + "---|" * (2 * len(GAPS)) + "\n"
            + "\n".join(motion_rows) + "\n\n"
            "#### The truth's power at DC (what a frozen pose gets right on NPSS)\n\n"
            "The global quaternions of the transition frames (after the 10 context frames), real part of the "
            "FFT squared, each feature weighted by its total power as NPSS weights it.\n\n"
            "| | " + " | ".join(f"gap {g}" for g in GAPS) + " |\n|---|" + "---|" * len(GAPS) + "\n"
            "| share of the power at DC | " + " | ".join(f"{100 * x:.2f} %" for x in shares) + " |\n")
    write_markdown(args.out, "lafan1_transition_stats.py", text, heading="LaFAN1 transitions: smoothing and motion")
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
