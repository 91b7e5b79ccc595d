"""Runs inside Blender (blender -b Male_Casual.blend --python zoo_test.py -- BUILD_PYTHON OUT.json ACTION).

The add-on lists the zoo models that fit the armature, runs the chosen one (zoo:NAME, no
checkpoint path) on an action in dense mode, and reports the keys it wrote beside what
aislib.zoo.load(NAME).inbetween_curves gives for the same keys, for tests/python/test_blender.py."""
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
build_python, out_path, action_name, model_name = argv[:4]

report = {}
try:
    aislib_inbetween.register()
    arm, action, scene = activate(action_name, build_python)
    report["fitting"] = [m["name"] for m in aislib_inbetween.zoo_models_for(arm, build_python)]
    report["panel_items"] = [i[0] for i in aislib_inbetween._zoo_items(scene, bpy.context)]
    scene.aislib_zoo_model = model_name
    report["checkpoint"] = aislib_inbetween.selected_checkpoint(scene)
    doc = aislib_inbetween.action_to_curves(action, scene.render.fps, arm)
    report["before"] = snapshot(action)
    report["result"] = list(bpy.ops.aislib.inbetween(keys_only=False))
    report["dense"] = snapshot(bpy.data.actions[action_name])
    import aislib
    expected = json.loads(aislib.zoo.load(model_name).inbetween_curves(json.dumps(doc))["curves"])
    report["expected"] = {f"{c['data_path']}[{c['array_index']}]": [[k["frame"], k["value"]] for k in c["keyframes"]]
                          for c in expected["fcurves"]}
except Exception:  # reported to pytest, which fails with it
    import traceback
    report["error"] = traceback.format_exc()
with open(out_path, "w") as f:
    json.dump(report, f)
