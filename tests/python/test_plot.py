"""`ais plot`: PNGs of controller curves, stick-figure strips and training curves, checked for size
and non-blank pixels."""
import os

import matplotlib
import numpy as np

from infer_support import WORK, ais, cut_bvh, data, lafan1_checkpoint

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402


def check_png(path, min_w=300, min_h=200):
    assert os.path.isfile(path)
    img = mpimg.imread(path)  # floats in [0, 1], [H, W, 3 or 4]
    h, w = img.shape[:2]
    assert w >= min_w and h >= min_h, (w, h)
    rgb = img[..., :3]
    ink = (rgb.min(axis=-1) < 0.9).mean()  # share of pixels that are not (near) white
    assert 0.005 < ink < 0.9, ink
    colour = (rgb.max(axis=-1) - rgb.min(axis=-1) > 0.2).mean()  # coloured (not grey) pixels
    return w, h, ink, colour


def test_curve_strip_and_training_plots():
    ckpt = lafan1_checkpoint()
    cut = cut_bvh(data("lafan1", "ground1_subject5.bvh"), os.path.join(WORK, "cut_plot.bvh"), 90)
    curves = os.path.join(WORK, "curves.png")
    ais("plot", "curves", "--model", ckpt, "--input", cut, "--keys-from", "dba", "--out", curves)
    w, h, ink, colour = check_png(curves, 600, 600)
    assert colour > 0.001  # prediction, keyposes and gates are drawn in colour
    strip = os.path.join(WORK, "strip.png")
    ais("plot", "strip", "--model", ckpt, "--input", cut, "--keys", "0,30,60,89", "--out", strip)
    check_png(strip, 300, 150)
    training = os.path.join(WORK, "training.png")
    ais("plot", "training", os.path.dirname(ckpt), "--out", training)
    check_png(training, 400, 250)


def test_blank_images_fail_the_check(tmp_path):
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6, 4))
    blank = str(tmp_path / "blank.png")
    fig.savefig(blank)
    plt.close(fig)
    try:
        check_png(blank)
    except AssertionError:
        return
    raise AssertionError("a blank image passed the check")
