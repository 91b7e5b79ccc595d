"""The model zoo (docs/models.md, "Model zoo"): every shipped model loads, matches its sha256 and
reproduces its index scores with the index's own `ais eval` command; zoo:NAME in `ais infer`,
`ais eval` and `ais model list --zoo`; aislib.zoo in Python; unknown names, corrupt files, rig
mismatches and the user zoo."""
import hashlib
import json
import os
import shlex
import shutil
import subprocess

import pytest

from infer_support import AIS, BUILD_PYTHON, ROOT, WORK, data

MODELS = os.path.join(ROOT, "models")
MAX_MODEL_BYTES = 5_000_000
MAX_ZOO_BYTES = 20_000_000


def empty_user_zoo(name):
    folder = os.path.join(WORK, "user_zoo_" + name)
    shutil.rmtree(folder, ignore_errors=True)
    return folder


def run_ais(args, user_zoo, check=True, timeout=600):
    """`ais ARGS` from the checkout's root (the index's commands use paths relative to it), with
    the user zoo at `user_zoo` so that no local model hides a shipped one."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", AISLIB_LOG="warn", AISLIB_MODELS=user_zoo)
    proc = subprocess.run([AIS, *args], capture_output=True, text=True, env=env, cwd=ROOT, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"ais {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def shipped():
    """The shipped index, read as the library reads it (through aislib.zoo with an empty user zoo)."""
    import aislib
    previous = os.environ.get("AISLIB_MODELS")
    os.environ["AISLIB_MODELS"] = empty_user_zoo("listing")
    try:
        return [m for m in aislib.zoo.list() if os.path.dirname(os.path.dirname(m["path"])) == MODELS]
    finally:
        if previous is None:
            del os.environ["AISLIB_MODELS"]
        else:
            os.environ["AISLIB_MODELS"] = previous


def command_args(command):
    words = shlex.split(command)
    assert words[0] == "ais", command
    return words[1:]


SHIPPED = shipped()
NAMES = [m["name"] for m in SHIPPED]


def test_the_zoo_ships_the_models_the_licences_allow_within_the_size_limits():
    assert {"quaternius_male", "quaternius_female", "synthetic_studio"} <= set(NAMES)
    assert not any("lafan1" in n for n in NAMES), "no weights trained on LaFAN1 (CC BY-NC-ND) ship"
    assert sum(m["bytes"] for m in SHIPPED) <= MAX_ZOO_BYTES
    for m in SHIPPED:
        assert m["licence"] and m["data"] and m["held_out"], m["name"]
        assert m["trained"]["command"].startswith("ais train ") and len(m["trained"]["revision"]) >= 40
        assert m["score_command"].startswith(f"ais eval --model zoo:{m['name']} ")


@pytest.mark.parametrize("name", NAMES)
def test_shipped_model_matches_its_sha256_and_reproduces_its_index_scores(name):
    m = next(x for x in SHIPPED if x["name"] == name)
    blob = open(m["path"], "rb").read()
    assert len(blob) == m["bytes"] <= MAX_MODEL_BYTES
    assert hashlib.sha256(blob).hexdigest() == m["sha256"]
    user = empty_user_zoo(name)
    if m["prepare_command"]:  # generated held-out data: made again from its seeds
        run_ais(command_args(m["prepare_command"]), user)
    out = os.path.join(WORK, f"zoo_{name}.json")
    run_ais(command_args(m["score_command"]) + ["--json", out], user)
    report = json.load(open(out))
    got = {}
    for s, v in report.get("sets", {}).items():
        got[f"{s}.stl1"], got[f"{s}.npss"] = v["stl1"], v["npss"]
    for g in report.get("lafan1", {}).get("gaps", []):
        for k in ("l2p", "l2q", "npss"):
            got[f"lafan1.{k}.{g['gap']}"] = g[k]
    assert set(got) == set(m["scores"])
    for k, v in m["scores"].items():
        assert got[k] == pytest.approx(v, abs=1e-5), k


def test_infer_with_the_quaternius_zoo_model_on_the_animators_keys():
    keys = data("quaternius", "Male_Casual", "Man_Walk.keys.json")
    out = os.path.join(WORK, "zoo_walk.keys.json")
    user = empty_user_zoo("infer")
    proc = run_ais(["infer", "--model", "zoo:quaternius_male", "--input", keys, "--out", out], user)
    assert "in-betweened from" in proc.stdout
    # The action keys 26 of the rig's 47 controllers: the others hold their rest pose, with a warning.
    assert "of the checkpoint's 47 controllers are not animated by the input" in proc.stderr
    strict = run_ais(["infer", "--model", "zoo:quaternius_male", "--input", keys, "--strict-rig", "--out", out], user,
                     check=False)
    assert strict.returncode == 5 and "missing controllers: " in strict.stderr
    src, res = json.load(open(keys)), json.load(open(out))
    first, last = (int(f) for f in src["frame_range"])
    by_path = {(c["data_path"], c["array_index"]): c for c in res["fcurves"]}
    for c in src["fcurves"]:
        written = {round(k["frame"]): k["value"] for k in by_path[(c["data_path"], c["array_index"])]["keyframes"]}
        assert set(range(first, last + 1)) <= set(written), c["data_path"]
        for k in c["keyframes"]:  # the animator's keys come back exactly
            assert written[round(k["frame"])] == pytest.approx(k["value"], abs=1e-6), c["data_path"]


def test_unknown_zoo_names_fail_and_list_the_known_ones():
    user = empty_user_zoo("unknown")
    for args in (["infer", "--model", "zoo:quaternius_mal", "--input", data("quaternius", "Male_Casual", "Man_Walk.keys.json"),
                  "--out", os.path.join(WORK, "x.keys.json")],
                 ["eval", "--model", "zoo:quaternius_mal", "--set", "prod", "--data", data("quaternius", "Male_Casual")]):
        proc = run_ais(args, user, check=False)
        assert proc.returncode == 2, proc.stderr
        assert "unknown zoo model 'quaternius_mal' (known: " in proc.stderr
        assert all(n in proc.stderr for n in NAMES)
        assert "did you mean 'quaternius_male'?" in proc.stderr


def test_a_model_of_another_rig_names_both_rigs_and_the_first_controller_that_differs():
    proc = run_ais(["infer", "--model", "zoo:synthetic_studio", "--input",
                    data("quaternius", "Male_Casual", "Man_Walk.keys.json"), "--out", os.path.join(WORK, "y.keys.json")],
                   empty_user_zoo("rig"), check=False)
    assert proc.returncode == 5, proc.stderr
    assert "the rig does not match the checkpoint's schema" in proc.stderr
    assert "controllers, the checkpoint " in proc.stderr and "the first that differs: '" in proc.stderr


def test_a_user_zoo_model_registers_lists_hides_the_shipped_one_and_is_verified():
    user = empty_user_zoo("register")
    src = next(x for x in SHIPPED if x["name"] == "synthetic_studio")
    proc = run_ais(["model", "register", src["path"], "--name", "quaternius_male", "--licence", "none: a test",
                    "--description", "a user model of the same name"], user)
    assert "registered zoo:quaternius_male in " + user in proc.stdout
    listing = run_ais(["model", "list", "--zoo"], user).stdout
    assert "quaternius_male: a user model of the same name" in listing
    assert listing.count("quaternius_male:") == 1  # the user's hides the shipped one
    assert "synthetic_studio: " in listing and "licence: " in listing
    summary = run_ais(["model", "summary", "--checkpoint", "zoo:quaternius_male"], user).stdout
    assert "D = 64" in summary
    # One flipped byte: the checkpoint error (exit 6), naming the file, before anything is loaded.
    path = os.path.join(user, "quaternius_male", "model.ckpt")
    blob = bytearray(open(path, "rb").read())
    blob[len(blob) // 2] ^= 0x01
    open(path, "wb").write(bytes(blob))
    proc = run_ais(["eval", "--model", "zoo:quaternius_male", "--set", "prod", "--data", data("quaternius", "Male_Casual")],
                   user, check=False)
    assert proc.returncode == 6, proc.stderr
    assert f"'{path}' is corrupt" in proc.stderr


def test_python_lists_loads_and_matches_zoo_models(monkeypatch):
    import aislib
    monkeypatch.setenv("AISLIB_MODELS", empty_user_zoo("python"))
    assert [m["name"] for m in aislib.zoo.list()] == sorted(NAMES)
    model = aislib.zoo.load("quaternius_male")
    assert isinstance(model, aislib.infer.Inbetweener)
    assert model.window == 24  # the training window, from the run's config.json beside it
    assert aislib.zoo.load("zoo:quaternius_male", window=0).window == 0
    assert aislib.zoo.resolve("zoo:synthetic_studio").endswith(os.path.join("synthetic_studio", "model.ckpt"))
    assert aislib.zoo.resolve("plain/path.ckpt") == "plain/path.ckpt"
    with pytest.raises(aislib.UsageError, match="unknown zoo model 'nope' \\(known: "):
        aislib.zoo.load("nope")
    # An action keys some of the rig's controllers: the models that know them all fit it.
    walk = open(data("quaternius", "Male_Casual", "Man_Walk.keys.json")).read()
    matching = {m["name"] for m in aislib.zoo.matching_curves(walk)}
    assert {"quaternius_male", "quaternius_female"} <= matching and "synthetic_studio" not in matching
    assert {m["name"] for m in aislib.zoo.matching(model.controllers[:5])} >= {"quaternius_male"}
    assert "quaternius_male" not in {m["name"] for m in aislib.zoo.matching(model.controllers[:5] + ["Tail"])}
    checkpoint = aislib.load_checkpoint("zoo:synthetic_studio")
    assert checkpoint.pose_dim == 64
