"""Real Blender (the Debian package, headless): the aislib add-on on an action of the Quaternius
.blend, and a BVH written by `ais infer` read by Blender's own BVH importer."""
import json
import os
import shutil
import subprocess

import pytest
import torch

from infer_support import BUILD_PYTHON, ROOT, WORK, ais, cut_bvh, data, lafan1_checkpoint, quaternius_checkpoint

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
