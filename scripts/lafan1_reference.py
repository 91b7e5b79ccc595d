#!/usr/bin/env python3
"""An independent plain-PyTorch Bi-LSTM on LaFAN1, to check aislib's own models against (issue 18).

The model, its masking, its loss and its training loop are written here from the benchmark's
definition, not from aislib's code: a 2-layer Bi-LSTM (torch.nn.LSTM) reads [pose or 0, mask bit]
and predicts an offset added to the linear interpolation between the last context frame and the
target, the "interpolation + offset" head, with its last layer at zero so that training starts at
the interpolation. It trains on the benchmark's layout: 10 context frames, a transition of
n ~ U[min_gap, max_gap] frames (one n per batch, so every n weighs the same), the target, with
plain L1 on the transition frames. aislib only provides the data (the same clips, split and
root-relative normalised windows) and the scorer (`aislib.eval.evaluate_lafan1`, the L2P/L2Q of
`ais eval --set lafan1`), so the numbers compare with `ais run experiments/lafan1.yaml`.

A row may also be aislib's own Bi-LSTM and head (through the bindings) trained by this same loop,
which tells aislib's model apart from its trainer.

    PYTHONPATH=build/python /usr/bin/python3 scripts/lafan1_reference.py --steps 1500 --batch 16 \
        --lr 2e-3 --seeds 0 1 2 --rows reference:1 reference:2 interp_offset:1 interp_offset:2 \
        --markdown results/lafan1_reference-quick.md
"""
import argparse
import statistics
import sys
import time

import torch

import aislib
from script_provenance import write_markdown

CONTEXT = 10


def training_windows(data, length, stride):
    """[W, length, D] root-relative normalised windows of every training clip."""
    out = []
    for c in data.train:
        n = data.clips[c].num_frames
        for start in range(0, n - length + 1, stride):
            out.append(aislib.train.window_pose(data, c, start, length))
    return torch.stack(out)


def lerp_keyframes(pose, known):
    """Linear interpolation between the last known frame at or before t and the first at or after."""
    B, T, D = pose.shape
    t = torch.arange(T).expand(B, T)
    prev = torch.cummax(torch.where(known, t, torch.full_like(t, -1)), 1).values.clamp(min=0)
    nxt = torch.flip(torch.cummin(torch.flip(torch.where(known, t, torch.full_like(t, T)), [1]), 1)
                     .values, [1]).clamp(max=T - 1)
    w = ((t - prev).float() / (nxt - prev).clamp(min=1).float()).unsqueeze(-1)
    at = lambda idx: torch.gather(pose, 1, idx.unsqueeze(-1).expand(B, T, D))
    return at(prev) + w * (at(nxt) - at(prev))


class Reference(torch.nn.Module):
    def __init__(self, dim, hidden, layers, depth):
        super().__init__()
        self.lstm = torch.nn.LSTM(dim + 1, hidden, num_layers=layers, batch_first=True,
                                  bidirectional=True)
        last = torch.nn.Linear(2 * hidden if depth == 1 else hidden, dim)
        torch.nn.init.zeros_(last.weight)  # start at the interpolation
        torch.nn.init.zeros_(last.bias)
        hidden_layers = [torch.nn.Linear(2 * hidden, hidden), torch.nn.LeakyReLU(0.01)] * (depth == 2)
        self.offset = torch.nn.Sequential(*hidden_layers, last)

    def forward(self, pose, known):
        """pose [B, T, D] (read at known frames only), known [B, T] bool -> prediction [B, T, D]."""
        k = known.float().unsqueeze(-1)
        h, _ = self.lstm(torch.cat([pose * k, 1 - k], -1))
        pred = lerp_keyframes(pose * k, known) + self.offset(h)
        return torch.where(known.unsqueeze(-1), pose, pred)


class AislibModel(torch.nn.Module):
    """aislib's Bi-LSTM and head (the C++ modules), trained by this script's loop."""

    def __init__(self, schema, hidden, layers, head, depth, prior):
        super().__init__()
        self.model = aislib.models.build_model(
            {"encoder": {"name": "bilstm", "bilstm": {"hidden": hidden, "layers": layers}},
             "head": {"name": head, "mlp": {"width": hidden, "depth": depth},
                      "interpolation_prior": prior}}, schema)
        self.params = torch.nn.ParameterList(self.model.parameters())

    def forward(self, pose, known):
        return self.model.forward(pose, known).p_pred

    def train(self, mode=True):
        self.model.train(mode)
        return self


def layout_mask(batch, total):
    known = torch.zeros(batch, total, dtype=torch.bool)
    known[:, :CONTEXT] = True
    known[:, total - 1] = True
    return known


def train_and_score(args, seed, data, windows, bench, head="reference", depth=1):
    """Trains one model (`head` "reference", or an aislib head name with the interpolation prior)
    and returns its LaFAN1 scores per gap and its training seconds."""
    torch.manual_seed(seed)
    if head == "reference":
        model = Reference(windows.shape[-1], args.hidden, args.layers, depth)
    else:
        model = AislibModel(data.schema, args.hidden, args.layers, head, depth, True)
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(args.steps, 1), eta_min=args.lr * 0.01)
    t0 = time.time()
    for step in range(1, args.steps + 1):
        gap = int(torch.randint(args.min_gap, args.max_gap + 1, ()).item())
        total = CONTEXT + gap + 1
        # Cropping keeps the root relative to frame 0, the first context frame, as at test time.
        pose = windows[torch.randint(0, windows.shape[0], (args.batch,))][:, :total]
        loss = (model(pose, layout_mask(args.batch, total)) - pose)[:, CONTEXT:total - 1].abs().mean()
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        sched.step()
        if step % 500 == 0:
            print(f"seed {seed} step {step} loss {loss.item():.4f} ({time.time() - t0:.0f} s)",
                  file=sys.stderr)
    model.train(False)
    norm = data.normalizer

    def predictor(batch, schema):
        # The scorer hands root-relative unnormalised poses, keyframes where keymask is set.
        known = batch.keymask
        pose = norm.normalise(batch.s0[..., :-1]) * known.unsqueeze(-1)
        with torch.no_grad():
            return norm.denormalise(model(pose, known))

    return aislib.eval.evaluate_lafan1(bench, predictor), time.time() - t0


def mean_std(values):
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def table(rows, baselines):
    gaps = [g["gap"] for g in baselines["slerp"]]
    interp = {g["gap"]: g["l2p"] for g in baselines["slerp"]}
    lines = ["| row | " + " | ".join(f"L2P {g}" for g in gaps) + " | " +
             " | ".join(f"L2Q {g}" for g in gaps) + " | L2P / Interp |", "|---" * (2 * len(gaps) + 2) + "|"]
    rows = {**rows, **{k: [v] for k, v in baselines.items()}}
    for name, runs in rows.items():
        l2p = [mean_std([r[i]["l2p"] for r in runs]) for i in range(len(gaps))]
        l2q = [mean_std([r[i]["l2q"] for r in runs]) for i in range(len(gaps))]
        ratio = " / ".join(f"{statistics.mean(r[i]['l2p'] for r in runs) / interp[g]:.2f}"
                           for i, g in enumerate(gaps))
        lines.append(f"| {name} | " + " | ".join(l2p + l2q) + f" | {ratio} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="../shared/data/lafan1")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--layers", type=int, default=2)
    ap.add_argument("--rows", nargs="+", default=["reference:1"],
                    help="HEAD:DEPTH per row: HEAD 'reference' (this script's model) or an aislib "
                    "head (e.g. interp_offset; its Bi-LSTM and head, with the interpolation prior, "
                    "trained by this loop), DEPTH the head MLP's: 1, one linear layer; 2, a hidden "
                    "layer of --hidden")
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--min-gap", type=int, default=5)
    ap.add_argument("--max-gap", type=int, default=45)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--markdown", help="write the table with its provenance here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    aislib.set_log_level("error")

    data = aislib.train.prepare_data(aislib.data.load_clips([args.data]), 0.05, "subject5", 0.05, 0, 65)
    windows = training_windows(data, CONTEXT + args.max_gap + 1, 20)
    bench = aislib.eval.load_lafan1(args.data)
    rows, seconds = {}, []
    for row in args.rows:
        head, depth = row.split(":")
        runs = []
        for seed in args.seeds:
            scores, t = train_and_score(args, seed, data, windows, bench, head, int(depth))
            runs.append(scores)
            seconds.append(t)
        rows[f"{head}, depth {depth}"] = runs
    baselines = {b: aislib.eval.evaluate_lafan1(bench, b) for b in ("zero_velocity", "slerp")}
    text = (f"Rows: HEAD, its MLP depth. Bi-LSTM {args.layers} x {args.hidden} per direction, "
            f"{args.steps} steps of {args.batch} windows (drawn from {windows.shape[0]}), lr "
            f"{args.lr} (cosine), seeds {args.seeds}, mean ± std; {statistics.mean(seconds):.0f} s "
            f"of training per run on {args.threads} thread(s); {bench.test_windows} test windows\n\n"
            + table(rows, baselines))
    print(text)
    if args.markdown:
        write_markdown(args.markdown, "lafan1_reference.py", text)


if __name__ == "__main__":
    main()
