#!/usr/bin/env python3
"""What the Quaternius animator's curves are made of, and how close a classical re-keying gets.

Reads the *.keys.json files (NumPy only, no aislib build) and reports:
  - the handle types of the keys, and how many curves are keyed on every frame of the clip's
    key union (the Prod keys the models are given);
  - a check of Blender's AUTO_CLAMPED handle rule as written here (independently, from Blender's
    calchandleNurb_intern for F-curves): the handles it gives from each curve's own keys against
    the handles stored in the file;
  - the mean absolute error, in curve units over the non-key frames, of curves rebuilt from their
    values at the union's frames: linear, a Catmull-Rom Hermite (flat at extrema), and Blender's
    AUTO_CLAMPED Bezier. Rotations are quaternion components here, not the 6D slots the models
    score, so these are curve-space figures, not STL1.

  /usr/bin/python3 scripts/quaternius_handles.py ../shared/data/quaternius \\
      --markdown results/quaternius_handles.md
"""
import argparse
import collections
import glob
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from script_provenance import provenance  # noqa: E402

# Blender's handle length factor for automatic handles (BKE curve.cc, calchandleNurb_intern).
BLENDER_AUTO_LENGTH = 2.5614


def correct_handles(p0, h1, h2, p3):
    """Blender's correct_bezpart: scale both handles when their x-extents overlap."""
    length = p3[0] - p0[0]
    len1 = h1[0] - p0[0]
    len2 = p3[0] - h2[0]
    if len1 + len2 == 0 or len1 + len2 <= length:
        return h1, h2
    f = length / (len1 + len2)
    h1 = (p0[0] + f * len1, p0[1] + f * (h1[1] - p0[1]))
    h2 = (p3[0] - f * len2, p3[1] - f * (p3[1] - h2[1]))
    return h1, h2


def bezier_at(p0, h1, h2, p3, frames):
    """y of the cubic Bezier segment at each frame in (p0.x, p3.x), x(u) solved by bisection."""
    h1 = (max(h1[0], p0[0]), h1[1])
    h2 = (min(h2[0], p3[0]), h2[1])
    h1, h2 = correct_handles(p0, h1, h2, p3)
    xs = np.array([p0[0], h1[0], h2[0], p3[0]])
    ys = np.array([p0[1], h1[1], h2[1], p3[1]])

    def bern(c, u):
        v = 1 - u
        return v**3 * c[0] + 3 * v * v * u * c[1] + 3 * v * u * u * c[2] + u**3 * c[3]

    lo = np.zeros(len(frames))
    hi = np.ones(len(frames))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = bern(xs, mid) < frames
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return bern(ys, 0.5 * (lo + hi))


def evaluate(keys, frames):
    """A curve given as [(frame, value, handle_left, handle_right, interpolation)], at frames."""
    frames = np.asarray(frames, float)
    kf = np.array([k[0] for k in keys])
    out = np.full(len(frames), float(keys[-1][1]))
    out[frames <= kf[0]] = keys[0][1]
    seg = np.searchsorted(kf, frames, side="right") - 1
    for j in range(len(keys) - 1):
        m = (seg == j) & (frames > kf[0])
        if not m.any():
            continue
        a, b = keys[j], keys[j + 1]
        f = frames[m]
        if a[4] == "CONSTANT":
            v = np.full(len(f), float(a[1]))
        elif a[4] == "LINEAR":
            v = a[1] + (f - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
        else:
            v = bezier_at((a[0], a[1]), a[3], b[2], (b[0], b[1]), f)
        out[m] = np.where(f == a[0], a[1], v)
    return out


def auto_clamped_handles(frames, values, extrapolation="CONSTANT"):
    """Blender's AUTO_CLAMPED handles of an F-curve's keys (fcurve_smoothing NONE):
    [(handle_left, handle_right)]. With constant extrapolation the end keys get flat handles
    (BKE_fcurve_handles_recalc's automatic ease in and out)."""
    n = len(frames)
    out = []
    for i in range(n):
        p2 = np.array([frames[i], values[i]])
        if n == 1:
            out.append(((p2[0] - 1, p2[1]), (p2[0] + 1, p2[1])))
            continue
        nxt = np.array([frames[i + 1], values[i + 1]]) if i + 1 < n else None
        prv = np.array([frames[i - 1], values[i - 1]]) if i > 0 else None
        p1 = prv if prv is not None else 2 * p2 - nxt  # an end key mirrors its only neighbour
        p3 = nxt if nxt is not None else 2 * p2 - prv
        dvec_a, dvec_b = p2 - p1, p3 - p2
        len_a, len_b = dvec_a[0], dvec_b[0]  # F-curves: x-extents
        len_a = len_a if len_a != 0 else 1.0
        len_b = len_b if len_b != 0 else 1.0
        tvec = dvec_b / len_b + dvec_a / len_a
        length = tvec[0] * BLENDER_AUTO_LENGTH
        len_a, len_b = min(len_a, 5 * len_b), min(len_b, 5 * len_a)
        h1 = p2 - tvec * (len_a / length)
        h2 = p2 + tvec * (len_b / length)
        if prv is not None and nxt is not None:
            ydiff1, ydiff2 = prv[1] - p2[1], nxt[1] - p2[1]
            if (ydiff1 <= 0 and ydiff2 <= 0) or (ydiff1 >= 0 and ydiff2 >= 0):
                h1[1] = h2[1] = p2[1]  # an extremum keeps flat handles
            else:
                left = right = False
                if (ydiff1 <= 0 and prv[1] > h1[1]) or (ydiff1 > 0 and prv[1] < h1[1]):
                    h1[1], left = prv[1], True
                if (ydiff2 <= 0 and nxt[1] > h2[1]) or (ydiff2 > 0 and nxt[1] < h2[1]):
                    h2[1], right = nxt[1], True
                if left:  # keep the handles aligned through the key
                    h2[1] = p2[1] + (p2[1] - h1[1]) / (p2[0] - h1[0]) * (h2[0] - p2[0])
                elif right:
                    h1[1] = p2[1] + (h2[1] - p2[1]) / (h2[0] - p2[0]) * (h1[0] - p2[0])
        elif extrapolation == "CONSTANT":
            h1[1] = h2[1] = p2[1]
        out.append((tuple(h1), tuple(h2)))
    return out


def rebuild(kind, frames, values, at, extrapolation):
    """The curve through (frames, values) evaluated at `at`, by one classical rule."""
    frames = np.asarray(frames, float)
    values = np.asarray(values, float)
    if kind == "linear" or len(frames) < 2:
        return np.interp(at, frames, values)
    if kind == "blender_auto_clamped":
        h = auto_clamped_handles(frames, values, extrapolation)
        keys = [(f, v, h[i][0], h[i][1], "BEZIER") for i, (f, v) in enumerate(zip(frames, values))]
        return evaluate(keys, at)
    # Catmull-Rom Hermite: slope (v[i+1] - v[i-1]) / (f[i+1] - f[i-1]), flat at extrema and ends.
    slope = np.zeros(len(frames))
    for i in range(1, len(frames) - 1):
        d1, d2 = values[i] - values[i - 1], values[i + 1] - values[i]
        if d1 * d2 > 0:
            slope[i] = (values[i + 1] - values[i - 1]) / (frames[i + 1] - frames[i - 1])
    j = np.clip(np.searchsorted(frames, at, side="right") - 1, 0, len(frames) - 2)
    h = frames[j + 1] - frames[j]
    t = (at - frames[j]) / h
    return ((2 * t**3 - 3 * t**2 + 1) * values[j] + (t**3 - 2 * t**2 + t) * h * slope[j] +
            (-2 * t**3 + 3 * t**2) * values[j + 1] + (t**3 - t**2) * h * slope[j + 1])


RULES = ["linear", "catmull_rom", "blender_auto_clamped"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", help="the quaternius data folder")
    ap.add_argument("--markdown", help="write the report here")
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.data, "*", "*.keys.json")))
    if not files:
        sys.exit(f"no *.keys.json under {a.data}")
    types = collections.Counter()
    full_union = curves_total = 0
    handle_err = []
    # action -> rule -> [sum |err|, count]; "own" rebuilds from each curve's own keys (an oracle).
    errs = collections.defaultdict(lambda: collections.defaultdict(lambda: [0.0, 0]))
    for path in files:
        d = json.load(open(path))
        action = d["action"].split("_", 1)[-1]
        start, end = d["frame_range"][0], d["frame_range"][-1]
        union = sorted({int(round(f)) for f in d["key_frames_union"]})
        frames = np.arange(start, end + 1, dtype=float)
        inbetween = np.array([f not in set(union) for f in frames.astype(int)])
        for cv in d["fcurves"]:
            ks = cv["keyframes"]
            curves_total += 1
            own = [int(round(k["frame"])) for k in ks]
            full_union += set(own) == set(union)
            for k in ks:
                types[k["handle_left_type"] + "/" + k["handle_right_type"]] += 1
            kf = [k["frame"] for k in ks]
            kv = [k["value"] for k in ks]
            # A one-key curve is constant: its handles do not matter (Blender gives them any length).
            for k, (hl, hr) in zip(ks if len(ks) > 1 else [], auto_clamped_handles(kf, kv, cv["extrapolation"])):
                if k["handle_left_type"] == "AUTO_CLAMPED" and k["handle_right_type"] == "AUTO_CLAMPED":
                    handle_err.append(max(abs(hl[1] - k["handle_left"][1]), abs(hr[1] - k["handle_right"][1]),
                                          abs(hl[0] - k["handle_left"][0]), abs(hr[0] - k["handle_right"][0])))
            truth = evaluate([(k["frame"], k["value"], k["handle_left"], k["handle_right"], k["interpolation"])
                              for k in ks], frames)
            at = frames[inbetween]
            if len(at) == 0:
                continue
            ukeys = np.array(union, float)
            uvals = truth[np.searchsorted(frames, ukeys)]
            for rule in RULES:
                e = np.abs(rebuild(rule, ukeys, uvals, at, cv["extrapolation"]) - truth[inbetween])
                errs[action][rule][0] += e.sum()
                errs[action][rule][1] += len(e)
            e = np.abs(rebuild("blender_auto_clamped", kf, kv, at, cv["extrapolation"]) - truth[inbetween])
            errs[action]["own"][0] += e.sum()
            errs[action]["own"][1] += len(e)

    lines = [provenance("quaternius_handles.py"), ""]
    lines.append(f"{len(files)} files, {curves_total} curves, {sum(types.values())} keys. Handle types "
                 "(left/right): " + ", ".join(f"{t} {n}" for t, n in types.most_common()) + ".")
    lines.append(f"Curves keyed on every frame of their clip's key union: {full_union} of {curves_total}.")
    he = np.array(handle_err)
    lines.append(f"AUTO_CLAMPED handles (curves of two keys or more) recomputed from each curve's own keys against the file's: "
                 f"{len(he)} keys, max |difference| {he.max():.2e}, {np.mean(he < 1e-4) * 100:.1f} % within 1e-4.")
    lines.append("")
    lines.append("Mean absolute error over the non-key frames (curve units: Blender location and quaternion "
                 "components) of each curve rebuilt from its values at the union's key frames; `own keys` "
                 "rebuilds with AUTO_CLAMPED from the curve's own keys (not available to an in-betweener).")
    lines.append("")
    lines.append("| action | " + " | ".join(RULES) + " | own keys |")
    lines.append("|---|" + "---|" * (len(RULES) + 1))
    total = collections.defaultdict(lambda: [0.0, 0])
    for action in sorted(errs):
        row = []
        for rule in RULES + ["own"]:
            s, n = errs[action][rule]
            total[rule][0] += s
            total[rule][1] += n
            row.append(f"{s / n:.5f}")
        lines.append(f"| {action} | " + " | ".join(row) + " |")
    lines.append("| **all** | " + " | ".join(f"**{total[r][0] / total[r][1]:.5f}**" for r in RULES + ["own"]) + " |")
    text = "\n".join(lines) + "\n"
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text)
    print(text)


if __name__ == "__main__":
    main()
