"""Runs inside Blender (blender -b FILE.blend --python addon_test.py -- CHECKPOINT BUILD_PYTHON OUT.json).

Loads the add-on from integrations/blender, runs it on an action of the open file in dense mode,
reloads the file, runs it in keys-only mode, and writes what it saw to OUT.json for the pytest driver
(tests/python/test_blender.py), which makes the assertions."""
import json
import os
import sys

import bpy

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "integrations", "blender"))
import aislib_inbetween  # noqa: E402

sys.path.insert(0, here)
from blender_support import activate, snapshot  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
checkpoint, build_python, out_path, action_name = argv[:4]


report = {}
try:
    aislib_inbetween.register()
    arm, action, scene = activate(action_name, build_python)
    scene.aislib_checkpoint = checkpoint
    report["frame_range"] = list(action.frame_range)
    report["before"] = snapshot(action)
    report["bl_options"] = sorted(aislib_inbetween.AISLIB_OT_inbetween.bl_options)
    report["dense_result"] = list(bpy.ops.aislib.inbetween(keys_only=False))
    report["dense"] = snapshot(bpy.data.actions[action_name])
    # Undo needs a window, which `blender -b` has not (ed.undo's poll fails): the operator's UNDO
    # flag is checked instead, and the file is reloaded for the keys-only run.
    bpy.ops.wm.revert_mainfile()
    report["reverted"] = snapshot(bpy.data.actions[action_name])
    arm, action, scene = activate(action_name, build_python)
    scene.aislib_checkpoint = checkpoint
    report["keys_only_result"] = list(bpy.ops.aislib.inbetween(keys_only=True))
    report["keys_only"] = snapshot(bpy.data.actions[action_name])
    # The frames where the model's beta says synthesis dominates, straight from the module.
    infer = aislib_inbetween._import_infer(build_python)
    doc = aislib_inbetween.action_to_curves(bpy.data.actions[action_name], scene.render.fps)
    out = infer.Inbetweener(checkpoint).inbetween_curves(json.dumps(doc), keys_only=True)
    report["synthesis_frames"] = out["key_frames"]
except Exception as e:  # reported to pytest, which fails with it
    import traceback
    report["error"] = traceback.format_exc()
with open(out_path, "w") as f:
    json.dump(report, f)
