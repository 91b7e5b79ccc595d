#!/usr/bin/python3
"""A straightforward PyTorch (eager) AIS-BiLSTM and its training step: the yardstick for aislib.

Written the way a researcher would: nn.LSTM(bidirectional=True), three nn.Sequential MLPs,
the uncertainty-weighted L1 loss, Adam (sigma_d in its own group), gradient clipping, and the data
preparation in Python on the main thread: uniform window sampling, DBA keyposes precomputed per
clip (exported by `bench_train --export DIR`) plus the window's first and last frames, the masked
input S0 and p_prev / p_next. Same shapes and defaults as aislib (torch's default
initialisation, lr 1e-3, clip 1.0). Not part of the library.

  ais_bilstm.py train --data DIR [--steps 8 --warmup 2 --batch 16 --frames 224 --threads 0]
  ais_bilstm.py infer [--frames 224 --iters 30 --dim 596 --threads 0]

Prints "BENCH name value=... unit=..." lines like the C++ benchmarks.
"""
import argparse
import os
import resource
import statistics
import time

import numpy as np
import torch
from torch import nn


class AisBiLstm(nn.Module):
    def __init__(self, dim, hidden=256, layers=2, width=256):
        super().__init__()
        self.lstm = nn.LSTM(dim + 1, hidden, layers, batch_first=True, bidirectional=True)

        def mlp():
            return nn.Sequential(nn.Linear(2 * hidden, width), nn.ReLU(), nn.Linear(width, dim))

        self.mlp_alpha, self.mlp_synth, self.mlp_beta = mlp(), mlp(), mlp()

    def forward(self, s0, p_prev, p_next, keymask):
        h, _ = self.lstm(s0)
        alpha = torch.sigmoid(self.mlp_alpha(h))
        p_interp = p_prev + alpha * (p_next - p_prev)
        p_synth = self.mlp_synth(h)
        beta = torch.sigmoid(self.mlp_beta(h))
        p_pred = p_interp + beta * (p_synth - p_interp)
        return torch.where(keymask.unsqueeze(-1), p_prev, p_pred)


def uncertainty_l1(pred, gt, sigma):
    s2 = sigma * sigma
    per_frame = ((pred - gt).abs() / (2 * s2) + torch.log1p(s2)).sum(-1)
    return per_frame.mean()


def load_npy(folder, name):
    return np.load(os.path.join(folder, name + ".npy"))


class Windows:
    """Uniform windows over the exported clips, keyposes from the clips' DBA keys."""

    def __init__(self, folder, frames, seed=0):
        self.poses = load_npy(folder, "poses")
        self.offsets = load_npy(folder, "offsets")
        self.keys = load_npy(folder, "keys")
        self.key_offsets = load_npy(folder, "key_offsets")
        self.frames = frames
        lengths = np.diff(self.offsets)
        self.clips = [c for c in range(len(lengths)) if lengths[c] >= frames]
        self.counts = np.cumsum([lengths[c] - frames + 1 for c in self.clips])
        self.rng = np.random.default_rng(seed)

    def window(self):
        r = self.rng.integers(0, self.counts[-1])
        j = int(np.searchsorted(self.counts, r, side="right"))
        clip = self.clips[j]
        start = r - (self.counts[j - 1] if j > 0 else 0)
        first = self.offsets[clip] + start
        pose = self.poses[first:first + self.frames]
        ck = self.keys[self.key_offsets[clip]:self.key_offsets[clip + 1]]
        ck = ck[(ck >= start) & (ck < start + self.frames)] - start
        key = np.zeros(self.frames, dtype=bool)
        key[ck] = True
        key[0] = key[-1] = True
        return pose, key

    def batch(self, size):
        poses, keys = zip(*(self.window() for _ in range(size)))
        poses = np.stack(poses)
        keys = np.stack(keys)
        t = np.arange(self.frames)
        # l(t): last keypose <= t, r(t): first keypose >= t.
        prev_idx = np.maximum.accumulate(np.where(keys, t, 0), axis=1)
        next_idx = np.flip(np.minimum.accumulate(
            np.flip(np.where(keys, t, self.frames - 1), axis=1), axis=1), axis=1)
        rows = np.arange(size)[:, None]
        p_prev = poses[rows, prev_idx]
        p_next = poses[rows, next_idx]
        s0 = np.concatenate([np.where(keys[..., None], poses, 0.0),
                             (~keys)[..., None].astype(np.float32)], axis=-1).astype(np.float32)
        return (torch.from_numpy(s0), torch.from_numpy(np.ascontiguousarray(p_prev)),
                torch.from_numpy(np.ascontiguousarray(p_next)), torch.from_numpy(keys),
                torch.from_numpy(np.ascontiguousarray(poses)))


def bench_line(name, value, unit, extra=""):
    print(f"BENCH {name} value={value:.6g} unit={unit}" + (f" {extra}" if extra else ""), flush=True)


def load_average():
    with open("/proc/loadavg") as f:
        return float(f.read().split()[0])


def train(args):
    data = Windows(args.data, args.frames)
    dim = data.poses.shape[1]
    torch.manual_seed(0)
    model = AisBiLstm(dim)
    sigma = nn.Parameter(torch.ones(dim))
    optimizer = torch.optim.Adam([{"params": model.parameters()}, {"params": [sigma]}], lr=1e-3)
    model.train()
    times = []
    t_start = None
    for step in range(args.warmup + args.steps):
        if step == args.warmup:
            t_start = time.perf_counter()
            cpu_start = time.process_time()
        t0 = time.perf_counter()
        s0, p_prev, p_next, keymask, target = data.batch(args.batch)
        pred = model(s0, p_prev, p_next, keymask)
        loss = uncertainty_l1(pred, target, sigma)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        if step >= args.warmup:
            times.append(time.perf_counter() - t0)
    elapsed = time.perf_counter() - t_start
    cpu = time.process_time() - cpu_start
    ctx = (f"threads={torch.get_num_threads()} batch={args.batch} frames={args.frames} D={dim} "
           f"load={load_average():.2f}")
    bench_line("train_windows_per_s", args.batch * args.steps / elapsed, "windows/s",
               ctx + f" steps={args.steps}")
    bench_line("train_step_median_ms", 1e3 * statistics.median(times), "ms", ctx)
    bench_line("train_step_cpu_ms", 1e3 * cpu / args.steps, "ms", ctx)
    bench_line("train_peak_rss", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "MiB", ctx)


def infer(args):
    torch.manual_seed(0)
    model = AisBiLstm(args.dim).eval()
    n = args.frames
    keys = torch.rand(1, n) < 0.1
    keys[:, 0] = keys[:, -1] = True
    poses = torch.rand(1, n, args.dim) * 2 - 1
    s0 = torch.cat([torch.where(keys.unsqueeze(-1), poses, torch.zeros(())),
                    (~keys).unsqueeze(-1).float()], -1)
    times = []
    with torch.no_grad():
        for i in range(3 + args.iters):
            t0 = time.perf_counter()
            model(s0, poses, poses, keys)
            if i >= 3:
                times.append(1e3 * (time.perf_counter() - t0))
    bench_line("infer_latency_b1_ms", statistics.median(times), "ms",
               f"threads={torch.get_num_threads()} frames={n} D={args.dim} iters={args.iters} "
               f"min_ms={min(times):.2f} load={load_average():.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["train", "infer"])
    parser.add_argument("--data", help="folder written by bench_train --export")
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--frames", type=int, default=224)
    parser.add_argument("--iters", type=int, default=30)
    parser.add_argument("--dim", type=int, default=596)
    parser.add_argument("--threads", type=int, default=0)
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    if args.mode == "train":
        if not args.data:
            parser.error("train needs --data (bench_train --export DIR)")
        train(args)
    else:
        infer(args)


if __name__ == "__main__":
    main()
