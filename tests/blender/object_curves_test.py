"""Runs inside Blender (blender -b --factory-startup --python object_curves_test.py -- CHECKPOINT
BUILD_PYTHON IN.keys.json OUT.json).

Builds an armature whose action holds the curves of IN.keys.json (curves of the armature object
itself and of its bones), exports the action with the add-on's exporter, runs the add-on's
operator in dense mode, and writes what it saw to OUT.json for the pytest driver
(tests/python/test_blender.py), which makes the assertions: the exported document, every F-curve's
keys, and the object's and the bones' transforms at every frame."""
import json
import os
import sys

import bpy

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "integrations", "blender"))
import aislib_inbetween  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
checkpoint, build_python, keys_path, out_path = argv[:4]


def bone_of(path):
    return path.split('"')[1] if path.startswith('pose.bones["') else None


def build(doc):
    """An armature (a chain of the doc's bones) animated by the doc's curves, keys as written."""
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    scene = bpy.context.scene
    arm = bpy.data.armatures.new("Rig")
    obj = bpy.data.objects.new("Rig", arm)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    paths = {c["data_path"] for c in doc["fcurves"]}
    bones = sorted({bone_of(p) for p in paths} - {None})
    bpy.ops.object.mode_set(mode="EDIT")
    parent = None
    for i, name in enumerate(bones):
        eb = arm.edit_bones.new(name)
        eb.head, eb.tail, eb.parent = (0, 0, i), (0, 0, i + 1), parent
        parent = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.rotation_mode = "QUATERNION" if "rotation_quaternion" in paths else "XYZ"
    for name in bones:
        quaternion = 'pose.bones["%s"].rotation_quaternion' % name in paths
        obj.pose.bones[name].rotation_mode = "QUATERNION" if quaternion else "XYZ"
    action = bpy.data.actions.new(doc["action"])
    obj.animation_data_create().action = action
    for c in doc["fcurves"]:
        fc = action.fcurves.new(c["data_path"], index=c["array_index"], action_group=c["group"] or "")
        fc.keyframe_points.add(len(c["keyframes"]))
        for p, k in zip(fc.keyframe_points, c["keyframes"]):
            p.co = (k["frame"], k["value"])
            p.interpolation = k["interpolation"]
            p.handle_left_type = p.handle_right_type = "FREE"
            p.handle_left, p.handle_right = k["handle_left"], k["handle_right"]
        fc.extrapolation = c["extrapolation"]
        fc.update()
    scene.render.fps, scene.render.fps_base = int(doc["fps"]), 1.0
    scene.frame_start, scene.frame_end = doc["frame_range"]
    return obj, action


def transforms(obj):
    def of(x):
        return {"location": list(x.location), "rotation_euler": list(x.rotation_euler),
                "rotation_quaternion": list(x.rotation_quaternion), "scale": list(x.scale)}
    return {"object": of(obj), "bones": {b.name: of(b) for b in obj.pose.bones}}


report = {}
try:
    aislib_inbetween.register()
    doc = json.load(open(keys_path))
    obj, action = build(doc)
    scene = bpy.context.scene
    scene.aislib_checkpoint = checkpoint
    scene.aislib_build_python = build_python
    report["exported"] = aislib_inbetween.action_to_curves(action, scene.render.fps, obj)
    report["result"] = list(bpy.ops.aislib.inbetween(keys_only=False))
    report["curves"] = {f"{fc.data_path}[{fc.array_index}]": [[p.co[0], p.co[1], p.type] for p in fc.keyframe_points]
                        for fc in action.fcurves}
    first, last = doc["frame_range"]
    report["frames"] = []
    for f in range(first, last + 1):
        scene.frame_set(f)
        report["frames"].append(transforms(obj))
    # An Euler order aislib does not read is refused by the exporter, naming the object.
    obj.rotation_mode = "ZXY"
    try:
        aislib_inbetween.action_to_curves(action, scene.render.fps, obj)
        report["zxy"] = "accepted"
    except ValueError as e:
        report["zxy"] = str(e)
except Exception:  # reported to pytest, which fails with it
    import traceback
    report["error"] = traceback.format_exc()
with open(out_path, "w") as f:
    json.dump(report, f)
