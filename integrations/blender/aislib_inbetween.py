"""aislib in-between: a Blender add-on that in-betweens an armature action's keyposes with a
trained AIS-BiLSTM checkpoint (docs/integrations.md).

The animator blocks keyposes; the panel "aislib in-between" (3D view sidebar, tab "aislib")
sends the action's keys to aislib and writes the predicted in-betweens back as BREAKDOWN keys,
in one undoable step. Keys the animator set (any type but BREAKDOWN) are the keyposes and are
never changed; earlier in-betweens (BREAKDOWN keys) are replaced on every run, so adding a key
and running again is the retake loop. Keys-only mode writes keys only where the model's beta
says synthesis dominates, as Bezier breakdown keys.

The model is a checkpoint file or a model of aislib's zoo: the panel lists the zoo models whose
rig fits the active armature's action (the model knows every controller the action animates),
and a chosen one is loaded as "zoo:NAME", verified against the zoo's sha256.

aislib's Python module must be importable: set the add-on preference / scene property
"aislib build" to the build/python folder (or put it on PYTHONPATH). Blender 3.4 as packaged by
Debian runs the system Python 3.11, which has Debian's torch.
"""
import json
import os
import sys

import bpy

bl_info = {
    "name": "aislib in-between",
    "author": "aislib",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > aislib",
    "description": "In-between keyposes with a trained AIS-BiLSTM model",
    "category": "Animation",
}

_models = {}
_fitting = {}  # zoo_models_for's answers


def _import_infer(build_python=""):
    for path in (build_python, os.environ.get("AISLIB_PYTHON_PATH", "")):
        if path and os.path.isdir(path) and path not in sys.path:
            sys.path.insert(0, path)
    import aislib  # noqa: F401  (checks the torch version it was built with)
    return aislib._aislib.infer


def _model(checkpoint, build_python=""):
    infer = _import_infer(build_python)
    if checkpoint.startswith("zoo:"):
        import aislib
        entry = aislib.zoo.find(checkpoint[len("zoo:"):])
        key, mtime = checkpoint, (entry["path"], entry["sha256"])
        if key not in _models or _models[key][0] != mtime:
            _models[key] = (mtime, aislib.zoo.load(checkpoint))  # verifies the sha256
        return _models[key][1]
    key = os.path.abspath(checkpoint)
    mtime = os.path.getmtime(key)
    if key not in _models or _models[key][0] != mtime:
        _models[key] = (mtime, infer.Inbetweener(key))
    return _models[key][1]


def zoo_models_for(obj, build_python=""):
    """The zoo models (aislib.zoo dicts) that can in-between the armature `obj`'s action: the
    model's rig has every controller the action animates (the others take rest values). An
    armature without an action fits none."""
    _import_infer(build_python)
    import aislib
    if obj.animation_data is None or obj.animation_data.action is None:
        return []
    doc = action_to_curves(obj.animation_data.action, 24.0)
    # The panel asks on every redraw, and matching verifies every model's sha256: remember the
    # answer per set of animated curves and zoo contents (the index alone is cheap to read).
    key = (tuple(sorted({c["data_path"] for c in doc["fcurves"]})),
           tuple((m["name"], m["sha256"]) for m in aislib.zoo.list()))
    if key not in _fitting:
        _fitting[key] = aislib.zoo.matching_curves(json.dumps(doc))
    return _fitting[key]


def _zoo_items(scene, context):
    items = [("", "(checkpoint file)", "use the Checkpoint path below")]
    obj = context.active_object if context else None
    if obj is None or obj.type != "ARMATURE":
        return items
    try:
        models = zoo_models_for(obj, bpy.path.abspath(scene.aislib_build_python))
    except Exception:  # aislib not importable yet: the checkpoint path still works
        return items
    for m in models:
        items.append((m["name"], m["name"], m["description"]))
    _zoo_items.cache = items  # Blender needs the strings to outlive the call
    return items


def selected_checkpoint(scene):
    """The model the operator runs: "zoo:NAME" when a zoo model is chosen, else the path."""
    if scene.aislib_zoo_model:
        return "zoo:" + scene.aislib_zoo_model
    return bpy.path.abspath(scene.aislib_checkpoint) if scene.aislib_checkpoint else ""


def _is_keypose(point):
    return point.type != "BREAKDOWN"


def _check_euler_modes(obj, action):
    """aislib reads rotation_euler curves in Blender's XYZ mode: curves of an object or bone in
    another rotation mode would be in-betweened as the wrong rotation, so they are refused."""
    wrong = []
    for fc in action.fcurves:
        if fc.data_path == "rotation_euler":
            owner, name = obj, "the armature object"
        elif fc.data_path.startswith('pose.bones["') and fc.data_path.endswith('"].rotation_euler'):
            bone = fc.data_path[len('pose.bones["'):-len('"].rotation_euler')]
            owner, name = obj.pose.bones.get(bone), "bone " + bone
        else:
            continue
        entry = "%s (%s)" % (name, owner.rotation_mode) if owner is not None else None
        if entry and owner.rotation_mode != "XYZ" and entry not in wrong:
            wrong.append(entry)
    if wrong:
        raise ValueError("rotation_euler curves are read in XYZ order, but these use another rotation "
                         "mode: " + ", ".join(wrong))


def action_to_curves(action, fps, obj=None):
    """The action's animator keys (not BREAKDOWN keys) in aislib's *.keys.json format: the bones'
    curves and the armature object's own (data paths location, rotation_quaternion,
    rotation_euler, scale), which aislib reads as its object controller. With `obj`, the object
    the action animates, Euler rotations in an order other than XYZ are refused."""
    if obj is not None:
        _check_euler_modes(obj, action)
    start, end = (int(round(f)) for f in action.frame_range)
    curves, frames = [], set()
    for fc in action.fcurves:
        keys = []
        for p in fc.keyframe_points:
            if not _is_keypose(p):
                continue
            frames.add(int(round(p.co[0])))
            keys.append({
                "frame": p.co[0], "value": p.co[1], "interpolation": p.interpolation,
                "handle_left": list(p.handle_left), "handle_right": list(p.handle_right),
                "handle_left_type": p.handle_left_type, "handle_right_type": p.handle_right_type,
                "easing": p.easing,
            })
        if not keys:
            continue
        curves.append({
            "data_path": fc.data_path, "array_index": fc.array_index,
            "group": fc.group.name if fc.group else None,
            "extrapolation": fc.extrapolation, "keyframes": keys,
        })
    return {
        "source_blend": os.path.basename(bpy.data.filepath), "action": action.name, "fps": float(fps),
        "frame_range": [start, end], "key_frames_union": sorted(float(f) for f in frames),
        "fcurves": curves,
    }


def inbetween_action(action, checkpoint, fps, keys_only=False, beta_threshold=0.5, locality=False,
                     build_python="", obj=None):
    """Runs the model on the action and writes the in-betweens back. Returns a summary dict.
    Curves come back on the data paths they were read from: a bone's on the bone, the object
    controller's (location, rotation_*, scale) on the armature object the action animates."""
    model = _model(checkpoint, build_python)
    doc = action_to_curves(action, fps, obj)
    previous = list(action.get("aislib_keys", [])) if locality else None
    out = model.inbetween_curves(json.dumps(doc), keys=None, keys_only=keys_only,
                                 beta_threshold=beta_threshold, allow_missing=True,
                                 previous_keys=previous, locality=locality)
    result = json.loads(out["curves"])
    keyposes = set(int(k) + doc["frame_range"][0] for k in out["keys"])
    written = 0
    for curve in result["fcurves"]:
        fc = action.fcurves.find(curve["data_path"], index=curve["array_index"])
        if fc is None:
            continue  # a controller of the rig this action does not animate: left alone
        # Earlier in-betweens go; the animator's keys stay.
        points = fc.keyframe_points
        for i in range(len(points) - 1, -1, -1):
            if not _is_keypose(points[i]):
                points.remove(points[i], fast=True)
        existing = set(int(round(p.co[0])) for p in points)
        for key in curve["keyframes"]:
            frame = int(round(key["frame"]))
            if frame in existing:
                continue
            kind = "KEYFRAME" if frame in keyposes else "BREAKDOWN"
            p = points.insert(frame, key["value"], options={"FAST"}, keyframe_type=kind)
            p.type = kind  # insert() may tag a key equal to its neighbours as a hold
            p.interpolation = "BEZIER" if keys_only else "LINEAR"
            written += 1
        fc.update()
    action["aislib_keys"] = sorted(int(k) for k in out["keys"])
    return {"written": written, "keys": out["keys"], "key_frames": out["key_frames"],
            "seconds": out["seconds"]}


class AISLIB_OT_inbetween(bpy.types.Operator):
    """In-between the active armature's action with aislib (undoable)"""

    bl_idname = "aislib.inbetween"
    bl_label = "aislib in-between"
    bl_options = {"REGISTER", "UNDO"}

    keys_only: bpy.props.BoolProperty(name="Keys only", default=False,
                                      description="Breakdown keys only where synthesis dominates (beta)")
    locality: bpy.props.BoolProperty(name="Locality", default=False,
                                     description="A retake changes only the segments next to new keys")
    beta_threshold: bpy.props.FloatProperty(name="Beta threshold", default=0.5, min=0.0, max=1.0)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "ARMATURE" and obj.animation_data is not None \
            and obj.animation_data.action is not None

    def execute(self, context):
        scene = context.scene
        checkpoint = selected_checkpoint(scene)
        if not checkpoint:
            self.report({"ERROR"}, "choose a zoo model or set the aislib checkpoint first")
            return {"CANCELLED"}
        fps = scene.render.fps / scene.render.fps_base
        try:
            obj = context.active_object
            summary = inbetween_action(obj.animation_data.action, checkpoint, fps,
                                       keys_only=self.keys_only, beta_threshold=self.beta_threshold,
                                       locality=self.locality,
                                       build_python=bpy.path.abspath(scene.aislib_build_python), obj=obj)
        except Exception as e:  # aislib's errors name the file, frame or controller
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, "aislib: %d keys written from %d keyposes in %.2f s"
                    % (summary["written"], len(summary["keys"]), summary["seconds"]))
        return {"FINISHED"}


class AISLIB_PT_panel(bpy.types.Panel):
    bl_label = "aislib in-between"
    bl_idname = "AISLIB_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "aislib"

    def draw(self, context):
        layout = self.layout
        layout.prop(context.scene, "aislib_zoo_model")
        layout.prop(context.scene, "aislib_checkpoint")
        layout.prop(context.scene, "aislib_build_python")
        row = layout.row()
        op = row.operator(AISLIB_OT_inbetween.bl_idname, text="In-between")
        op.keys_only = False
        op = row.operator(AISLIB_OT_inbetween.bl_idname, text="Keys only")
        op.keys_only = True


_classes = (AISLIB_OT_inbetween, AISLIB_PT_panel)


def register():
    bpy.types.Scene.aislib_checkpoint = bpy.props.StringProperty(name="Checkpoint", subtype="FILE_PATH")
    bpy.types.Scene.aislib_zoo_model = bpy.props.EnumProperty(
        name="Zoo model", items=_zoo_items,
        description="a model of aislib's zoo whose rig fits the active armature")
    bpy.types.Scene.aislib_build_python = bpy.props.StringProperty(
        name="aislib build", subtype="DIR_PATH", description="the build/python folder of aislib")
    for c in _classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
    del bpy.types.Scene.aislib_checkpoint
    del bpy.types.Scene.aislib_zoo_model
    del bpy.types.Scene.aislib_build_python


if __name__ == "__main__":
    register()
