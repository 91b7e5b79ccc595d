"""spline_blender against Blender itself: the Quaternius curves' AUTO_CLAMPED handles were computed
by Blender and stored in the files, so a curve whose keys all carry them is Blender's in-between of
its keys. The baseline, given only the key values, must redraw it."""
import torch

import aislib
from bindings_support import data_dir


def blender_drawn_curves(path):
    """Curves of >= 3 integer-frame keys, all AUTO_CLAMPED Bezier, with constant extrapolation."""
    clip = aislib.io.read_curves(str(path))
    for curve in clip.curves:
        keys = curve.keys
        if len(keys) < 3 or curve.extrapolation != aislib.io.CurveExtrapolation.CONSTANT:
            continue
        if all(k.handle_left_type == "AUTO_CLAMPED" and k.handle_right_type == "AUTO_CLAMPED"
               and k.interpolation == aislib.io.KeyInterpolation.BEZIER
               and k.frame == int(k.frame) for k in keys):
            yield curve


def test_spline_blender_redraws_blenders_auto_clamped_curves():
    checked = 0
    worst = 0.0
    for path in sorted((data_dir() / "quaternius" / "Male_Casual").glob("*.keys.json")):
        for curve in blender_drawn_curves(path):
            first, last = int(curve.keys[0].frame), int(curve.keys[-1].frame)
            frames = range(first, last + 1)
            truth = torch.tensor([curve.evaluate(f) for f in frames], dtype=torch.float64)
            key_index = [int(k.frame) - first for k in curve.keys]
            mb = aislib.rig.make_masked_batch(truth.view(1, -1, 1), keys=[key_index])
            out = aislib.eval.spline(mb, tangents="blender").view(-1)
            worst = max(worst, float((out - truth).abs().max()))
            checked += 1
    assert checked >= 50, f"only {checked} curves drawn by Blender's AUTO_CLAMPED rule"
    # The files store handles as float32 (about 1e-7 at these curves' scale of 0.1-4 units).
    assert worst < 1e-6


def test_spline_blender_by_name():
    p = torch.tensor([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 3.0], dtype=torch.float64).view(1, -1, 1)
    mb = aislib.rig.make_masked_batch(p, keys=[[0, 3, 6]])
    schema = aislib.rig.RigSchema([aislib.rig.Controller(
        "a", [aislib.rig.Attribute("v", aislib.rig.AttributeKind.scalar)])])
    out = aislib.eval.spline(mb, tangents="blender")
    assert torch.allclose(aislib.eval.baseline("spline_blender")(mb, schema), out)
    assert "spline_blender" in aislib.eval.baseline_names()
    # 0 -> 1 -> 3 rises, and AUTO_CLAMPED handles never pass a neighbouring key: the segment
    # 0 -> 3 rises monotonically and stays below key 3's value.
    assert 0 < float(out[0, 1, 0]) < float(out[0, 2, 0]) < 1
