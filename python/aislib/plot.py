"""Pictures of in-betweening results (matplotlib, Agg backend; docs/infer.md).

Three figures, each from a small JSON file that ``ais plot`` (or ``ais run``) writes:

* ``curves``: controller curves like the paper's Figure 3 -- ground truth, prediction, the input
  keyposes as dotted vertical lines, and the AIS head's alpha and beta below each curve;
* ``strip``: stick figures of a skeleton clip, ground truth in colour and prediction in grey;
* ``training``: loss and validation STL1 over steps from a run's ``metrics.jsonl``.

Run as a script (it needs only numpy and matplotlib, not the compiled module):
    python3 plot.py curves DATA.json OUT.png
    python3 plot.py strip DATA.json OUT.png
    python3 plot.py training RUN/metrics.jsonl OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

KEY_STYLE = dict(color="0.45", linestyle=":", linewidth=1.0)


def _keylines(ax, keys):
    for k in keys:
        ax.axvline(k, **KEY_STYLE)


def plot_curves(data, out):
    """Figure-3-style curves: one row per pose dimension, curve on top, alpha/beta below."""
    dims = data["dims"]
    keys = data.get("keys", [])
    rows = len(dims)
    fig, axes = plt.subplots(2 * rows, 1, figsize=(9, 2.6 * rows), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.2] * rows}, squeeze=False)
    for i, d in enumerate(dims):
        ax, gate = axes[2 * i, 0], axes[2 * i + 1, 0]
        t = np.arange(len(d["pred"]))
        if d.get("gt") is not None:
            ax.plot(t, d["gt"], color="black", linewidth=1.6, label="ground truth")
        ax.plot(t, d["pred"], color="tab:blue", linewidth=1.4, label="prediction")
        ax.plot(keys, np.asarray(d["pred"])[keys], "o", color="tab:red", markersize=3.5, label="keyposes")
        _keylines(ax, keys)
        ax.set_ylabel(d["name"], fontsize=8)
        if i == 0:
            ax.legend(loc="upper right", fontsize=7, ncol=3)
        if d.get("alpha") is not None:
            gate.plot(t, d["alpha"], color="tab:orange", linewidth=1.1, label="alpha")
        if d.get("beta") is not None:
            gate.plot(t, d["beta"], color="tab:green", linewidth=1.1, label="beta")
        gate.set_ylim(-0.05, 1.05)
        _keylines(gate, keys)
        gate.set_ylabel("gates", fontsize=8)
        if i == 0 and (d.get("alpha") is not None or d.get("beta") is not None):
            gate.legend(loc="upper right", fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("frame")
    fig.suptitle(data.get("title", ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=data.get("dpi", 100))
    plt.close(fig)


def plot_strip(data, out):
    """Stick figures side by side (a horizontal axis against the up axis), GT colour, pred grey."""
    gt = np.asarray(data["gt"], dtype=float)      # [N, J, 3]
    pred = np.asarray(data["pred"], dtype=float)  # [N, J, 3]
    parents = data["parents"]
    frames = data["frames"]
    keys = set(data.get("keys", []))
    up = data.get("up", 1)
    side = data.get("side", 0)
    spacing = data.get("spacing")
    both = np.concatenate([gt[frames], pred[frames]])
    height = both[..., up].max() - both[..., up].min()
    width = np.ptp(both[..., side], axis=-1).max()
    step = spacing if spacing else 1.2 * max(width, 0.4 * height, 1e-6)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(frames)), 3.2))
    for i, f in enumerate(frames):
        for pose, colour, lw, z in ((pred[f], "0.6", 2.0, 1), (gt[f], "tab:red" if f in keys else "tab:blue", 1.3, 2)):
            x0 = pose[0, side]
            for j, p in enumerate(parents):
                if p < 0:
                    continue
                ax.plot([pose[p, side] - x0 + i * step, pose[j, side] - x0 + i * step],
                        [pose[p, up], pose[j, up]], color=colour, linewidth=lw, zorder=z,
                        solid_capstyle="round")
        ax.text(i * step, both[..., up].min() - 0.08 * height, str(f), ha="center", fontsize=7,
                color="tab:red" if f in keys else "black")
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(data.get("title", ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=data.get("dpi", 100))
    plt.close(fig)


def read_metrics(path):
    records = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line:
                records.append(json.loads(line))
    return records


def plot_training(records, out, title=""):
    """Training loss and validation STL1 against the step."""
    loss = [(r["step"], r["loss"]) for r in records if "loss" in r]
    val = [(r["step"], r["val_stl1"]) for r in records if "val_stl1" in r]
    if not loss and not val:
        raise ValueError("metrics hold neither 'loss' nor 'val_stl1' records")
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if loss:
        s, v = zip(*loss)
        ax.plot(s, v, color="tab:blue", label="training loss")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    if val:
        ax2 = ax.twinx()
        s, v = zip(*val)
        ax2.plot(s, v, "o-", color="tab:green", markersize=3, label="validation STL1")
        ax2.set_ylabel("validation STL1")
        ax2.legend(loc="upper center", fontsize=8)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv):
    if len(argv) != 4 or argv[1] not in ("curves", "strip", "training"):
        sys.stderr.write(__doc__)
        return 2
    kind, src, out = argv[1:]
    if kind == "training":
        plot_training(read_metrics(src), out, title=src)
    else:
        with open(src) as f:
            data = json.load(f)
        (plot_curves if kind == "curves" else plot_strip)(data, out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
