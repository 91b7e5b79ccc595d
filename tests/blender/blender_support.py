"""Shared by the scripts that run inside Blender for tests/python/test_blender.py."""
import bpy


def snapshot(action):
    """Every key of every curve of the action: {"data_path[index]": [[frame, value, type], ...]}."""
    return {f"{fc.data_path}[{fc.array_index}]": [[p.co[0], p.co[1], p.type] for p in fc.keyframe_points]
            for fc in action.fcurves}


def activate(action_name, build_python):
    """Makes the open file's armature the active object, playing `action_name`; returns
    (armature, action, scene) with the scene's aislib build folder set."""
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    action = bpy.data.actions[action_name]
    arm.animation_data.action = action
    bpy.context.view_layer.objects.active = arm
    scene = bpy.context.scene
    scene.aislib_build_python = build_python
    return arm, action, scene
