"""aislib in-between for Maya (run with mayapy or from Maya's Script Editor; docs/integrations.md).

Reads the keys of the selected controllers (translate, rotate, scale and keyable scalar
attributes), runs an aislib checkpoint through the Python module on them, and writes the dense
in-betweens back as breakdown keys (or, with keys_only, only where the model's beta says
synthesis dominates). The animator's own keys are the keyposes and are never changed.

    import sys; sys.path[:0] = ["/path/to/aislib/build/python", "/path/to/aislib/integrations/maya"]
    import aislib_maya
    aislib_maya.inbetween_selected("/path/to/best.ckpt", keys_only=False)

The exchange goes through aislib's curve format (*.keys.json): every controller becomes a
"bone" of the rig: translate -> location, rotate (degrees, rotate order xyz) -> rotation_euler
(radians, Blender's XYZ, the same R = Rz Ry Rx), scale -> scale, other attributes -> custom
properties. The checkpoint must have been trained on curves of the same controllers.

This script needs Maya (maya.cmds), so it cannot be tested here; the .anim files of `ais infer`
are tested against the format's grammar instead (tests/python/test_infer_cli.py).
"""
import json
import math

from maya import cmds  # noqa: F401  (only inside Maya)

import aislib

_VECTOR = {"translate": ("location", 1.0), "rotate": ("rotation_euler", math.pi / 180.0), "scale": ("scale", 1.0)}


def _curves_of(controllers):
    fcurves, frames = [], set()
    first, last = None, None
    for node in controllers:
        for attr in cmds.listAttr(node, keyable=True) or []:
            plug = node + "." + attr
            times = cmds.keyframe(plug, query=True, timeChange=True) or []
            if not times:
                continue
            values = cmds.keyframe(plug, query=True, valueChange=True)
            breakdown = set(cmds.keyframe(plug, query=True, breakdown=True) or [])
            parent = attr[:-1] if attr[-1:] in "XYZ" and attr[:-1] in _VECTOR else None
            if parent:
                path = 'pose.bones["%s"].%s' % (node, _VECTOR[parent][0])
                index, factor = "XYZ".index(attr[-1]), _VECTOR[parent][1]
            else:
                path, index, factor = 'pose.bones["%s"]["%s"]' % (node, attr), 0, 1.0
            keys = []
            for t, v in zip(times, values):
                if t in breakdown:
                    continue  # earlier in-betweens are not keyposes
                frames.add(int(round(t)))
                keys.append({"frame": t, "value": v * factor, "interpolation": "BEZIER",
                             "handle_left": [t - 1.0 / 3.0, v * factor], "handle_right": [t + 1.0 / 3.0, v * factor]})
            if keys:
                fcurves.append({"data_path": path, "array_index": index, "group": node,
                                "extrapolation": "CONSTANT", "keyframes": keys})
    if not frames:
        raise RuntimeError("the selected controllers have no keys")
    first, last = min(frames), max(frames)
    fps = {"film": 24, "pal": 25, "ntsc": 30, "game": 15, "show": 48, "palf": 50, "ntscf": 60}[cmds.currentUnit(q=True, time=True)]
    return {"action": "maya", "fps": float(fps), "frame_range": [first, last],
            "key_frames_union": sorted(float(f) for f in frames), "fcurves": fcurves}


def inbetween_selected(checkpoint, keys_only=False, beta_threshold=0.5):
    controllers = cmds.ls(selection=True) or []
    if not controllers:
        raise RuntimeError("select the controllers to in-between")
    doc = _curves_of(controllers)
    model = aislib._aislib.infer.Inbetweener(checkpoint)
    out = model.inbetween_curves(json.dumps(doc), keys_only=keys_only, beta_threshold=beta_threshold,
                                 allow_missing=True)
    result = json.loads(out["curves"])
    first = doc["frame_range"][0]
    keyposes = set(first + k for k in out["keys"])
    for curve in result["fcurves"]:
        path = curve["data_path"]
        node = path.split('"')[1]
        if "][" in path:
            plug, factor = node + "." + path.split('"')[3], 1.0
        else:
            prop = path.rsplit(".", 1)[1]
            parent = next(p for p, (name, _) in _VECTOR.items() if name == prop)
            plug, factor = node + "." + parent + "XYZ"[curve["array_index"]], 1.0 / _VECTOR[parent][1]
        for key in curve["keyframes"]:
            frame = int(round(key["frame"]))
            if frame in keyposes:
                continue
            cmds.setKeyframe(plug, time=frame, value=key["value"] * factor, breakdown=True,
                             inTangentType="spline" if keys_only else "linear",
                             outTangentType="spline" if keys_only else "linear")
    return out
