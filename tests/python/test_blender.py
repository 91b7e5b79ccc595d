"""Real Blender (the Debian package, headless): the aislib add-on on an action of the Quaternius
.blend and on an action that animates the armature object itself, and a BVH written by `ais infer`
read by Blender's own BVH importer."""
import json
import math
import os
import shutil
import subprocess

import pytest
import torch

from infer_support import (BUILD_PYTHON, ROOT, WORK, ais, cut_bvh, data, lafan1_checkpoint, quaternius_checkpoint,
                           tiny_checkpoint)

BLENDER = shutil.which("blender") or "/usr/bin/blender"


def run_blender(args, out):
    assert os.path.isfile(BLENDER), "blender is missing: scripts/setup.sh installs the Debian package"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", AISLIB_LOG="warn",
               PYTHONPATH=BUILD_PYTHON + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([BLENDER, "-b", "--factory-startup", *args], capture_output=True, text=True,
                          env=env, timeout=240)
    assert os.path.isfile(out), f"blender wrote no report ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    report = json.load(open(out))
    assert "error" not in report, report["error"]
    return report


def test_addon_writes_inbetweens_and_keeps_keyposes():
    ckpt = quaternius_checkpoint()
    out = os.path.join(WORK, "addon.json")
    blend = data("quaternius", "Male_Casual", "Male_Casual.blend")
    script = os.path.join(ROOT, "tests", "blender", "addon_test.py")
    r = run_blender([blend, "--python", script, "--", ckpt, BUILD_PYTHON, out, "Man_Walk"], out)
    assert r["dense_result"] == ["FINISHED"] and r["keys_only_result"] == ["FINISHED"]
    first, last = (int(f) for f in r["frame_range"])
    frames = set(range(first, last + 1))
    before, dense = r["before"], r["dense"]
    keyposes = {int(round(k[0])) for keys in before.values() for k in keys}
    assert len(keyposes) < len(frames)
    for path, keys in before.items():
        written = {int(round(k[0])): k for k in dense[path]}
        # A key on every frame; the animator's keys untouched (same value, same type).
        assert set(written) == frames, path
        for frame, value, kind in keys:
            assert written[int(round(frame))][1] == value and written[int(round(frame))][2] == kind, path
        for f, k in written.items():
            assert (k[2] == "BREAKDOWN") == (f not in keyposes), (path, f)
    # One undoable step (Blender pushes an undo step for operators with UNDO; `blender -b` has no
    # window to run ed.undo in).
    assert r["bl_options"] == ["REGISTER", "UNDO"]
    assert r["reverted"] == before
    # Keys-only: breakdown keys at the frames where synthesis dominates, nothing else added.
    sparse = r["keys_only"]
    expected = {first + f for f in r["synthesis_frames"]}
    for path, keys in sparse.items():
        added = {int(round(k[0])) for k in keys if k[2] == "BREAKDOWN"}
        assert added == expected - keyposes, path
        assert {int(round(k[0])) for k in keys} == expected | {int(round(k[0])) for k in before[path]}


def test_blender_bvh_importer_matches_aislib_fk():
    ckpt = lafan1_checkpoint()
    cut = cut_bvh(data("lafan1", "ground1_subject5.bvh"), os.path.join(WORK, "cut60.bvh"), 60)
    bvh = os.path.join(WORK, "blender_in.bvh")
    ais("infer", "--model", ckpt, "--input", cut, "--keys-from", "dba", "--out", bvh)
    out = os.path.join(WORK, "bvh_import.json")
    r = run_blender(["--python", os.path.join(ROOT, "tests", "blender", "bvh_import_test.py"), "--", bvh, out], out)
    import aislib
    positions, names = aislib._aislib.infer.bvh_joint_positions(bvh)
    imported = torch.tensor(r["frames"], dtype=torch.float64)  # [N, J, 3] in Blender's bone order
    order = [r["names"].index(n) for n in names]
    imported = imported[:, order]
    assert imported.shape == positions.shape
    err = (imported - positions).abs().max().item()
    assert err < 1e-3, err


def object_action(name, frames, phase):
    """A .keys.json document that animates the armature object (location, rotation_euler, scale)
    and two bones (Hips location + rotation_quaternion, Spine rotation_quaternion), BEZIER keys
    with flat handles at five frames."""
    keys = [0, 6, 13, 21, frames - 1]
    curves = []

    def add(path, index, group, value):
        kf = []
        for k, f in enumerate(keys):
            left = (f - keys[k - 1]) / 3 if k > 0 else 1.0
            right = (keys[k + 1] - f) / 3 if k + 1 < len(keys) else 1.0
            v = value(f)
            kf.append({"frame": float(f), "value": v, "interpolation": "BEZIER",
                       "handle_left": [f - left, v], "handle_right": [f + right, v]})
        curves.append({"data_path": path, "array_index": index, "group": group, "extrapolation": "CONSTANT",
                       "keyframes": kf})

    for i in range(3):
        add("location", i, "Object Transforms", lambda f, i=i: (i + 1) * math.sin(phase + 0.15 * f + i) + 0.05 * f)
    for i in range(3):
        add("rotation_euler", i, "Object Transforms", lambda f, i=i: 0.6 * math.sin(phase + 0.1 * f + 2 * i))
    for i in range(3):
        add("scale", i, "Object Transforms", lambda f, i=i: 1 + 0.2 * math.sin(phase + 0.2 * f + i))
    for i in range(3):
        add('pose.bones["Hips"].location', i, "Hips", lambda f, i=i: 0.1 * math.cos(phase + 0.3 * f + i))
    for bone, speed in (("Hips", 0.2), ("Spine", 0.3)):
        for i in range(4):
            def q(f, i=i, speed=speed):
                a = 0.5 * math.sin(phase + speed * f)
                return [math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)][i]
            add('pose.bones["%s"].rotation_quaternion' % bone, i, bone, q)
    return {"action": name, "fps": 24.0, "frame_range": [0, frames - 1],
            "key_frames_union": [float(f) for f in keys], "fcurves": curves}


def test_addon_applies_object_curves_to_the_armature_object():
    folder = os.path.join(WORK, "object_clips")
    os.makedirs(folder, exist_ok=True)
    for n, phase in enumerate((0.3, 1.1, 2.0)):
        with open(os.path.join(folder, "Act_%d.keys.json" % n), "w") as f:
            json.dump(object_action("Act_%d" % n, 32, phase), f, indent=1)
    ckpt = tiny_checkpoint("object_curves", [folder], window=16, steps=20)
    source = os.path.join(folder, "Act_0.keys.json")
    out = os.path.join(WORK, "object_curves.json")
    script = os.path.join(ROOT, "tests", "blender", "object_curves_test.py")
    r = run_blender(["--python", script, "--", ckpt, BUILD_PYTHON, source, out], out)
    assert r["result"] == ["FINISHED"]
    doc = json.load(open(source))
    # The add-on's exporter emits the object's own curves, keys as keyed (Blender stores floats).
    exported = {(c["data_path"], c["array_index"]): c for c in r["exported"]["fcurves"]}
    for c in doc["fcurves"]:
        e = exported[(c["data_path"], c["array_index"])]
        assert [k["frame"] for k in e["keyframes"]] == [k["frame"] for k in c["keyframes"]]
        for a, b in zip(e["keyframes"], c["keyframes"]):
            assert abs(a["value"] - b["value"]) < 1e-6, c["data_path"]
    assert {p for p, _ in exported if not p.startswith("pose.bones")} == {"location", "rotation_euler", "scale"}
    # What aislib itself predicts for that document.
    import aislib
    expected = json.loads(aislib._aislib.infer.Inbetweener(ckpt).inbetween_curves(
        json.dumps(r["exported"]), keys_only=False)["curves"])
    assert not any(aislib.rig.OBJECT_CONTROLLER in c["data_path"] for c in expected["fcurves"])
    keyposes = {int(k) for k in doc["key_frames_union"]}
    frames = r["frames"]
    # No curve was added (none on a bone named after the object controller): the object's own.
    assert set(r["curves"]) == {f"{p}[{i}]" for p, i in exported}
    for c in expected["fcurves"]:
        path, i = c["data_path"], c["array_index"]
        written = r["curves"][f"{path}[{i}]"]
        # A key on every frame; the animator's keys stay keys, the rest are breakdowns.
        assert [int(round(k[0])) for k in written] == list(range(32)), path
        assert all((k[2] == "KEYFRAME") == (int(round(k[0])) in keyposes) for k in written), path
        bone = path.split('"')[1] if path.startswith("pose.bones") else None
        prop = path.rsplit(".", 1)[-1]
        for key in c["keyframes"]:
            f = int(round(key["frame"]))
            owner = frames[f]["object"] if bone is None else frames[f]["bones"][bone]
            assert abs(owner[prop][i] - key["value"]) < 1e-5, (path, i, f)
    # The object itself moves: it is the object that carries the location curves, not a bone.
    xs = [f["object"]["location"][0] for f in frames]
    assert max(xs) - min(xs) > 0.5
    assert "the armature object (ZXY)" in r["zxy"]


def test_addon_lists_and_runs_the_zoo_model_of_the_armatures_rig():
    """No training and no checkpoint path: the panel offers the zoo models that fit Male_Casual's
    armature, and the chosen one writes exactly what aislib.zoo.load(...) predicts."""
    out = os.path.join(WORK, "addon_zoo.json")
    blend = data("quaternius", "Male_Casual", "Male_Casual.blend")
    script = os.path.join(ROOT, "tests", "blender", "zoo_test.py")
    r = run_blender([blend, "--python", script, "--", BUILD_PYTHON, out, "Man_Walk", "quaternius_male"], out)
    assert {"quaternius_male", "quaternius_female"} <= set(r["fitting"])
    assert "synthetic_studio" not in r["fitting"]  # another rig
    assert set(r["fitting"]) <= set(r["panel_items"])
    assert r["checkpoint"] == "zoo:quaternius_male"
    assert r["result"] == ["FINISHED"]
    for path, keys in r["before"].items():
        written = {int(round(k[0])): k for k in r["dense"][path]}
        expected = {int(round(f)): v for f, v in r["expected"][path]}
        assert set(expected) <= set(written), path
        for frame, value in expected.items():
            assert written[frame][1] == pytest.approx(value, abs=1e-5), (path, frame)
        for frame, value, kind in keys:  # the animator's keys are kept, value and type
            assert written[int(round(frame))][1] == value and written[int(round(frame))][2] == kind, path
