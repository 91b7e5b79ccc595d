"""Runs inside Blender (blender -b --factory-startup --python bvh_import_test.py -- IN.bvh OUT.json).

Imports a BVH with Blender's own importer (bpy.ops.import_anim.bvh) without axis conversion or
scaling, and writes every pose bone's world-space head position at every frame to OUT.json."""
import json
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
bvh_path, out_path = argv[:2]
report = {}
try:
    # Debian's Blender 3.4 importer opens files with mode 'rU', which Python 3.11 (the Python it
    # runs) no longer accepts; the same open() without the obsolete 'U' (universal newlines are
    # the default) lets the unmodified importer run.
    import builtins
    from io_anim_bvh import import_bvh
    import_bvh.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)
    # Y forward / Z up is Blender's own frame: the importer's axis conversion is then the identity.
    bpy.ops.import_anim.bvh(filepath=bvh_path, axis_forward="Y", axis_up="Z", global_scale=1.0,
                            frame_start=0, use_fps_scale=False, rotate_mode="NATIVE")
    obj = bpy.context.active_object
    scene = bpy.context.scene
    names = [b.name for b in obj.pose.bones]
    frames = []
    first, last = (int(round(f)) for f in obj.animation_data.action.frame_range)
    for f in range(first, last + 1):
        scene.frame_set(f)
        frames.append([list(obj.matrix_world @ obj.pose.bones[n].head) for n in names])
    report = {"names": names, "first": first, "frames": frames}
except Exception:
    import traceback
    report["error"] = traceback.format_exc()
with open(out_path, "w") as f:
    json.dump(report, f)
