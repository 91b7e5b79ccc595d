#!/usr/bin/python3
"""Independent NumPy reference for aislib's evaluation metrics (run by tests/cpp/test_*.cpp).

Written from the definitions (the LaFAN1 benchmark's protocol as described in issue 5 and
../shared/reference/systems.md), not from the C++ code. Every mode writes one JSON file.

  metrics_reference.py npss DIR        DIR/pred.npy, DIR/gt.npy [B, T, D] -> DIR/out.json {"npss"}
  metrics_reference.py l2 DIR          DIR/{pred_pos,gt_pos}.npy [B, T, J, 3], DIR/{mean,std}.npy
                                       [J*3], DIR/{pred_q,gt_q}.npy [B, T, J, 4] -> {"l2p", "l2q"}
  metrics_reference.py lafan1 OUT --train A.bvh ... --test B.bvh ... [--gaps 5 15 30 45]
                                       the whole protocol with the Zero-V and Interp baselines
"""
import argparse
import json
import math
import os
import sys

import numpy as np


# --- metrics -------------------------------------------------------------------------------------

def npss(gt, pred):
    """gt, pred [B, T, D]. Power spectra over T (real part of the full FFT, squared)."""
    gt_power = np.real(np.fft.fft(gt, axis=1)) ** 2
    pred_power = np.real(np.fft.fft(pred, axis=1)) ** 2
    gt_total = gt_power.sum(axis=1)
    pred_total = pred_power.sum(axis=1)
    gt_cdf = np.cumsum(gt_power / gt_total[:, None, :], axis=1)
    pred_cdf = np.cumsum(pred_power / pred_total[:, None, :], axis=1)
    emd = np.abs(gt_cdf - pred_cdf).sum(axis=1)  # L1 over T
    return float(np.average(emd, weights=gt_total))


def l2p(pred_pos, gt_pos, mean, std):
    b, t = pred_pos.shape[:2]
    p = (pred_pos.reshape(b, t, -1) - mean) / std
    g = (gt_pos.reshape(b, t, -1) - mean) / std
    return float(np.mean(np.sqrt(np.sum((p - g) ** 2, axis=-1))))


def l2q(pred_q, gt_q):
    b, t = pred_q.shape[:2]
    d = (pred_q - gt_q).reshape(b, t, -1)
    return float(np.mean(np.sqrt(np.sum(d * d, axis=-1))))


# --- quaternions (w, x, y, z), Hamilton product ----------------------------------------------------

def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qmatrix(q):
    """Rotation matrix of unit quaternions [..., 4] -> [..., 3, 3]."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def fk(local_q, root, offsets, parents):
    """Global quaternions by quaternion products; each offset is turned by the matrix of its
    parent's global quaternion. The quaternions are applied as they are (no re-normalisation)."""
    J = len(parents)
    gq = [None] * J
    gx = [None] * J
    for j in range(J):
        p = parents[j]
        if p < 0:
            gq[j] = local_q[..., j, :]
            gx[j] = root
        else:
            gq[j] = qmul(gq[p], local_q[..., j, :])
            gx[j] = gx[p] + np.einsum('...ij,j->...i', qmatrix(gq[p]), offsets[j])
    return np.stack(gq, -2), np.stack(gx, -2)


# --- BVH -----------------------------------------------------------------------------------------

def read_bvh(path):
    with open(path) as f:
        lines = f.read().split('\n')
    names, parents, offsets, channels = [], [], [], []
    stack = []
    i = 0
    while not lines[i].strip().startswith('MOTION'):
        tok = lines[i].split()
        if tok and tok[0] in ('ROOT', 'JOINT'):
            parents.append(stack[-1] if stack else -1)
            names.append(tok[1])
            stack.append(len(names) - 1)
        elif tok and tok[0] == 'End':
            stack.append(None)
        elif tok and tok[0] == '}':
            stack.pop()
        elif tok and tok[0] == 'OFFSET' and stack[-1] is not None:
            offsets.append([float(v) for v in tok[1:4]])
        elif tok and tok[0] == 'CHANNELS':
            channels.append(tok[2:2 + int(tok[1])])
        i += 1
    frames = int(lines[i + 1].split()[1])
    data = np.array(' '.join(lines[i + 3:]).split(), dtype=np.float64)
    ncols = sum(len(c) for c in channels)
    motion = data.reshape(-1, ncols)[:frames]
    return names, parents, np.array(offsets), channels, motion


def axis_quat(angle, axis):
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + 'XYZ'.index(axis)] = np.sin(angle / 2)
    return q


def load_clip(path):
    names, parents, offsets, channels, motion = read_bvh(path)
    col = 0
    quats = []
    root = np.tile(offsets[0], (motion.shape[0], 1))
    for j, ch in enumerate(channels):
        rot = []
        for c in ch:
            if c.endswith('position'):
                root[:, 'XYZ'.index(c[0])] = motion[:, col]
            else:
                rot.append(axis_quat(np.radians(motion[:, col]), c[0]))
            col += 1
        q = rot[-1]
        for r in reversed(rot[:-1]):
            q = qmul(r, q)
        quats.append(q)
    quats = np.stack(quats, 1)  # [F, J, 4]
    # Sign continuity, frame by frame against the fixed previous frame.
    for t in range(1, quats.shape[0]):
        flip = np.sum(quats[t] * quats[t - 1], axis=-1) < 0
        quats[t, flip] = -quats[t, flip]
    return names, parents, offsets, quats, root


def windows(path, window, stride, past):
    names, parents, offsets, quats, root = load_clip(path)
    F = quats.shape[0]
    qs, xs = [], []
    i = 0
    while i + window < F:
        q = quats[i:i + window].copy()
        x = root[i:i + window].copy()
        x[:, 0] -= x[:, 0].mean()
        x[:, 2] -= x[:, 2].mean()
        # Facing at frame past-1: the root's +Y axis, on the ground plane.
        f = qmatrix(q[past - 1, 0]) @ np.array([0.0, 1.0, 0.0])
        theta = math.atan2(-f[2], f[0])  # yaw that takes +X onto f
        undo = axis_quat(np.array(-theta), 'Y')
        q[:, 0] = qmul(np.broadcast_to(undo, q[:, 0].shape), q[:, 0])
        x = x @ qmatrix(undo).T
        qs.append(q)
        xs.append(x)
        i += stride
    return parents, offsets, np.array(qs), np.array(xs)


def unit(q):
    """The benchmark's quaternion normalisation: q / (|q| + 1e-8)."""
    return q / (np.sqrt(np.sum(q * q, axis=-1, keepdims=True)) + 1e-8)


def slerp(q0, q1, a):
    """The benchmark's Interp rotation: both keys made unit, shortest path, plain lerp when
    1 - |dot| < 0.01, the result made unit again."""
    q0, q1 = unit(q0), unit(q1)
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    d = np.abs(d)
    lin = (1 - d) < 0.01
    om = np.arccos(np.clip(d, -1, 1))
    so = np.where(lin, 1.0, np.sin(om))
    w0 = np.where(lin, 1 - a, np.sin((1 - a) * om) / so)
    w1 = np.where(lin, a, np.sin(a * om) / so)
    return unit(w0 * q0 + w1 * q1)


def lafan1(out, train, test, gaps, past=10):
    parents, offsets = None, None
    train_pos = []
    train_windows = 0
    for path in train:
        p, o, q, x = windows(path, 50, 20, past)
        if parents is None:
            parents, offsets = p, o  # the first training window's skeleton
        if len(q):
            train_windows += len(q)
            _, gx = fk(q, x, offsets, parents)
            train_pos.append(gx.reshape(-1, len(parents) * 3))
    allpos = np.concatenate(train_pos, 0)
    mean, std = allpos.mean(0), allpos.std(0)
    tq, tx = [], []
    for path in test:
        _, _, q, x = windows(path, 65, 40, past)
        if len(q):
            tq.append(q)
            tx.append(x)
    tq, tx = np.concatenate(tq, 0), np.concatenate(tx, 0)
    result = {'train_windows': train_windows, 'test_windows': int(tq.shape[0]),
              'mean': mean.tolist(), 'std': std.tolist(), 'gaps': {}}
    for n in gaps:
        gt_q, gt_x = tq[:, past:past + n], tx[:, past:past + n]
        gq, gx = fk(gt_q, gt_x, offsets, parents)
        preds = {}
        preds['zerov'] = (np.repeat(tq[:, past - 1:past], n, 1), np.repeat(tx[:, past - 1:past], n, 1))
        a = np.linspace(0, 1, n + 2, dtype=np.float32)[1:-1].astype(np.float64)  # float32 weights
        x0, x1 = tx[:, past - 1:past], tx[:, past + n:past + n + 1]
        q0, q1 = tq[:, past - 1:past], tq[:, past + n:past + n + 1]
        preds['interp'] = (slerp(q0, q1, a[None, :, None, None]), x0 + a[None, :, None] * (x1 - x0))
        scores = {}
        for name, (pq, px) in preds.items():
            pgq, pgx = fk(pq, px, offsets, parents)
            scores[name] = {'l2p': l2p(pgx, gx, mean, std), 'l2q': l2q(pgq, gq),
                            'npss': npss(gq.reshape(gq.shape[0], n, -1),
                                         pgq.reshape(pgq.shape[0], n, -1))}
        result['gaps'][str(n)] = scores
    with open(out, 'w') as f:
        json.dump(result, f)


def main():
    mode = sys.argv[1]
    if mode == 'npss':
        d = sys.argv[2]
        v = npss(np.load(os.path.join(d, 'gt.npy')), np.load(os.path.join(d, 'pred.npy')))
        json.dump({'npss': v}, open(os.path.join(d, 'out.json'), 'w'))
    elif mode == 'l2':
        d = sys.argv[2]
        ld = lambda n: np.load(os.path.join(d, n + '.npy'))
        json.dump({'l2p': l2p(ld('pred_pos'), ld('gt_pos'), ld('mean'), ld('std')),
                   'l2q': l2q(ld('pred_q'), ld('gt_q'))}, open(os.path.join(d, 'out.json'), 'w'))
    elif mode == 'lafan1':
        ap = argparse.ArgumentParser()
        ap.add_argument('out')
        ap.add_argument('--train', nargs='+', required=True)
        ap.add_argument('--test', nargs='+', required=True)
        ap.add_argument('--gaps', nargs='+', type=int, default=[5, 15, 30, 45])
        a = ap.parse_args(sys.argv[2:])
        lafan1(a.out, a.train, a.test, a.gaps)
    else:
        sys.exit('unknown mode ' + mode)


if __name__ == '__main__':
    main()
