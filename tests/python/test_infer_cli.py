"""`ais infer` end to end on real files: BVH with DBA keys, curve files, Maya .anim checked against
the format's documented grammar by an independent parser, the retake loop with locality, and the
clear errors."""
import json
import os
import re

import pytest

from infer_support import WORK, ais, cut_bvh, data, lafan1_checkpoint, quaternius_checkpoint

# --- an independent reader of Maya's .anim grammar (animImportExport, version 1.1) ------------
TIME_UNITS = {"game", "film", "pal", "ntsc", "show", "palf", "ntscf", "hour", "min", "sec", "millisec"}
LINEAR_UNITS = {"mm", "cm", "m", "km", "in", "ft", "yd", "mi"}
ANGULAR_UNITS = {"rad", "deg", "min", "sec"}
TANGENTS = {"global", "fixed", "linear", "flat", "step", "slow", "fast", "spline", "clamped", "plateau",
            "stepnext", "auto"}
INFINITY = {"constant", "linear", "cycle", "cycleRelative", "oscillate"}
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def parse_anim(text):
    """Statements end with ';' (or are '{' / '}' lines); returns header dict and curve list."""
    lines = [l.split("//")[0].split("#")[0].strip() for l in text.splitlines()]
    lines = [l for l in lines if l]
    header, curves, i = {}, [], 0
    while i < len(lines) and not lines[i].startswith("anim "):
        m = re.match(r"^(\w+) (\S+);$", lines[i])
        assert m, f"bad header line {lines[i]!r}"
        header[m.group(1)] = m.group(2)
        i += 1
    assert header.get("animVersion") == "1.1"
    assert "mayaVersion" in header
    assert header["timeUnit"] in TIME_UNITS
    assert header["linearUnit"] in LINEAR_UNITS and header["angularUnit"] in ANGULAR_UNITS
    assert NUMBER.match(header["startTime"]) and NUMBER.match(header["endTime"])
    while i < len(lines):
        tok = lines[i].rstrip(";").split()
        assert lines[i].endswith(";") and tok[0] == "anim" and len(tok) == 7, lines[i]
        assert all(t.isdigit() for t in tok[4:])
        assert tok[1].split(".")[-1] == tok[2]
        curve = {"path": tok[1], "attr": tok[2], "node": tok[3], "keys": []}
        assert lines[i + 1] == "animData {"
        i += 2
        fields = {}
        while lines[i] != "keys {":
            m = re.match(r"^(\w+) (\S+);$", lines[i])
            assert m, lines[i]
            fields[m.group(1)] = m.group(2)
            i += 1
        assert fields["input"] == "time"
        assert fields["output"] in {"time", "linear", "angular", "unitless"}
        assert fields["weighted"] in {"0", "1"}
        assert fields["preInfinity"] in INFINITY and fields["postInfinity"] in INFINITY
        curve["output"] = fields["output"]
        i += 1
        while lines[i] != "}":
            tok = lines[i].rstrip(";").split()
            assert lines[i].endswith(";") and len(tok) == 7, lines[i]
            assert NUMBER.match(tok[0]) and NUMBER.match(tok[1]), lines[i]
            assert tok[2] in TANGENTS and tok[3] in TANGENTS, lines[i]
            assert tok[4] in "01" and tok[5] in "01" and tok[6] in "01"
            curve["keys"].append((float(tok[0]), float(tok[1]), tok[2], tok[3], tok[6] == "1"))
            i += 1
        assert lines[i + 1] == "}", "animData block not closed"
        i += 2
        times = [k[0] for k in curve["keys"]]
        assert times == sorted(set(times)), "key times must increase"
        curves.append(curve)
    return header, curves


def test_anim_parser_rejects_broken_files():
    good = ("animVersion 1.1;\nmayaVersion 2020;\ntimeUnit film;\nlinearUnit cm;\nangularUnit deg;\n"
            "startTime 0;\nendTime 1;\nanim rotate.rotateX rotateX Hips 0 1 0;\nanimData {\n input time;\n"
            " output angular;\n weighted 0;\n preInfinity constant;\n postInfinity constant;\n keys {\n"
            "  0 1 linear linear 1 1 0;\n  1 2 linear linear 1 1 0;\n }\n}\n")
    parse_anim(good)
    for bad in (good.replace("film", "24fps"), good.replace("1 2 linear", "1 2 curvy"),
                good.replace("0 1 linear linear 1 1 0;", "0 1 linear linear 1 1 0")):
        with pytest.raises(AssertionError):
            parse_anim(bad)


@pytest.fixture(scope="module")
def cut():
    return cut_bvh(data("lafan1", "ground1_subject5.bvh"), os.path.join(WORK, "cut120.bvh"), 120)


def bvh_rows(path):
    lines = open(path).read().splitlines()
    m = next(i for i, l in enumerate(lines) if l.strip().startswith("Frame Time"))
    return [[float(v) for v in l.split()] for l in lines[m + 1:] if l.strip()]


def printed_keys(stdout):
    m = re.search(r"keyposes: ([\d,]+)", stdout)
    assert m, stdout
    return [int(k) for k in m.group(1).split(",")]


def test_bvh_round_trip_keeps_keyposes_and_is_continuous(cut):
    ckpt = lafan1_checkpoint()
    out = os.path.join(WORK, "dense.bvh")
    proc = ais("infer", "--model", ckpt, "--input", cut, "--keys-from", "dba", "--out", out)
    assert "time:" in proc.stdout
    keys = printed_keys(proc.stdout)
    src, dst = bvh_rows(cut), bvh_rows(out)
    assert len(dst) == len(src) == 120
    for k in keys:
        assert dst[k] == pytest.approx(src[k], abs=5e-7), k  # the file's own values, %.6f-printed
    # No Euler flips: an in-between moves less than 90 degrees from the frame before on every
    # rotation channel, although the input itself wraps by 360 degrees inside this clip. (A keypose
    # row keeps the input's own angles, wraps and Euler solution, so it is not checked here.)
    for t in range(1, 120):
        if t not in keys:
            assert max(abs(a - b) for a, b in zip(dst[t][3:], dst[t - 1][3:])) < 90, t
    assert any(abs(a - b) > 300 for t in range(1, 120) for a, b in zip(src[t][3:], src[t - 1][3:])), \
        "the clip should hold one of the input's own 360-degree wraps"


def test_anim_output_follows_the_grammar_and_keeps_keys(cut):
    ckpt = lafan1_checkpoint()
    out = os.path.join(WORK, "dense.anim")
    proc = ais("infer", "--model", ckpt, "--input", cut, "--keys", "0,20,45,80,119", "--out", out)
    header, curves = parse_anim(open(out).read())
    assert header["timeUnit"] == "ntsc" and header["linearUnit"] == "cm"
    src = bvh_rows(cut)
    hips_tx = next(c for c in curves if c["node"] == "Hips" and c["attr"] == "translateX")
    assert len(hips_tx["keys"]) == 120 and hips_tx["output"] == "linear"
    # LaFAN1's root channels: X Y Z position then Z Y X rotation; keyposes exact.
    hips_rz = next(c for c in curves if c["node"] == "Hips" and c["attr"] == "rotateZ")
    for k in (0, 20, 45, 80, 119):
        assert hips_tx["keys"][k][1] == pytest.approx(src[k][0], abs=1e-9)
        assert hips_rz["keys"][k][1] == pytest.approx(src[k][3], abs=1e-9)
    assert {c["output"] for c in curves if c["path"].startswith("rotate.")} == {"angular"}
    # Keys-only: breakdowns where beta > threshold, plain keys at the keyposes.
    out2 = os.path.join(WORK, "sparse.anim")
    ais("infer", "--model", ckpt, "--input", cut, "--keys", "0,20,45,80,119", "--out", out2, "--keys-only",
        "--beta-threshold", "0.3")
    _, sparse = parse_anim(open(out2).read())
    keys = sparse[0]["keys"]
    assert [k[0] for k in keys if not k[4]] == [0, 20, 45, 80, 119]
    assert all(k[2] == "spline" for k in keys)


def test_curve_file_round_trip():
    ckpt = quaternius_checkpoint()
    src = data("quaternius", "Male_Casual", "Man_Walk.keys.json")
    out = os.path.join(WORK, "walk.keys.json")
    proc = ais("infer", "--model", ckpt, "--input", src, "--allow-missing", "--out", out)
    doc, orig = json.load(open(out)), json.load(open(src))
    frames = orig["frame_range"][1] - orig["frame_range"][0] + 1
    assert len(doc["key_frames_union"]) == frames
    by_path = {(c["data_path"], c["array_index"]): c for c in doc["fcurves"]}
    for c in orig["fcurves"]:
        written = {k["frame"]: k["value"] for k in by_path[(c["data_path"], c["array_index"])]["keyframes"]}
        for k in c["keyframes"]:
            assert written[k["frame"]] == k["value"], (c["data_path"], k["frame"])  # keyposes exact
    sparse = os.path.join(WORK, "walk_sparse.keys.json")
    ais("infer", "--model", ckpt, "--input", src, "--allow-missing", "--out", sparse, "--keys-only")
    assert len(json.load(open(sparse))["key_frames_union"]) < frames


def test_retake_with_locality_changes_only_the_neighbouring_segments(cut):
    ckpt = lafan1_checkpoint()
    keys = "0,30,60,90,119"
    before, after, wide = (os.path.join(WORK, n) for n in ("r0.bvh", "r1.bvh", "r2.bvh"))
    # One model window over the whole clip (--window 0), so that the Bi-LSTM sees every key.
    ais("infer", "--model", ckpt, "--input", cut, "--window", "0", "--keys", keys, "--out", before)
    ais("infer", "--model", ckpt, "--input", cut, "--window", "0", "--keys", keys, "--fix", "45=from_input",
        "--locality", "--out", after)
    ais("infer", "--model", ckpt, "--input", cut, "--window", "0", "--keys", keys, "--fix", "45=from_input",
        "--out", wide)
    a, b, w, src = bvh_rows(before), bvh_rows(after), bvh_rows(wide), bvh_rows(cut)
    changed = [t for t in range(120) if a[t] != b[t]]
    assert changed and min(changed) > 30 and max(changed) < 60
    assert b[45] == pytest.approx(src[45], abs=5e-7)
    assert any(a[t] != w[t] for t in range(1, 30)), "without --locality the whole clip is re-inferred"


def test_clear_errors(cut):
    ckpt = lafan1_checkpoint()
    out = os.path.join(WORK, "err.bvh")
    cases = [
        (["--keys", "0,50,40"], "keyposes must be sorted and unique: 40 after 50"),
        (["--keys", "0,500"], "keypose 500 is out of range [0, 119]"),
        (["--keys", "7"], "need at least 2 keyposes, got 1"),
        ([], "a BVH input needs --keys FRAMES or --keys-from dba|FILE"),
    ]
    for extra, message in cases:
        proc = ais("infer", "--model", ckpt, "--input", cut, "--out", out, *extra, check=False)
        assert proc.returncode != 0 and message in proc.stderr, (extra, proc.stderr)
    # A rig that is not the checkpoint's: the quaternius curves on the LaFAN1 model.
    proc = ais("infer", "--model", ckpt, "--input", data("quaternius", "Male_Casual", "Man_Walk.keys.json"),
               "--out", os.path.join(WORK, "err.keys.json"), check=False)
    assert proc.returncode == 5
    assert "the rig does not match the checkpoint's schema: extra controllers: " in proc.stderr
    assert "missing controllers: " in proc.stderr and "LeftUpLeg" in proc.stderr
