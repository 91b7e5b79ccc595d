"""The experiment runner from Python, with a callback per logged step."""
import pytest

import aislib
from test_bindings_checkpoint import TRAIN_YAML

EXPERIMENT = TRAIN_YAML.replace("name: tiny\n", "") + """
experiment:
  name: tiny_heads
  seeds: [0]
  variants:
    ais: [model.head.name=ais]
  baselines: [slerp]
"""


def test_run_experiment_with_overrides_and_callback(tmp_path):
    path = tmp_path / "tiny_heads.yaml"
    path.write_text(EXPERIMENT)
    calls = []
    result = aislib.run_experiment(str(path), overrides={"train.steps": 6, "train.val_every": 3},
                                   runs_dir=str(tmp_path / "runs"),
                                   results_dir=str(tmp_path / "results"),
                                   on_log=lambda run, record: calls.append((run, record)))
    assert result["rows"] == ["ais", "slerp"]
    assert result["sets"] == ["algo"]
    ais = result["scores"]["ais"]["algo"][0]
    slerp = result["scores"]["slerp"]["algo"][0]
    assert ais["stl1"] > 0 and slerp["stl1"] > 0
    assert "| ais" in result["markdown"] or "ais" in result["markdown"]
    written = (tmp_path / "results" / "tiny_heads-default.md").read_text()
    assert written == result["markdown"]
    assert "revision: " in written and "aislib.run_experiment(" in written and "wall time: " in written
    runs = {run for run, _ in calls}
    assert len(runs) == 1
    steps = [r["step"] for _, r in calls if "loss" in r]
    assert steps and max(steps) == 6
    # A second call skips the finished run: no training, no callback, the same scores.
    calls.clear()
    again = aislib.run_experiment(str(path), overrides=["train.steps=6", "train.val_every=3"],
                                  runs_dir=str(tmp_path / "runs"),
                                  results_dir=str(tmp_path / "results"),
                                  on_log=lambda run, record: calls.append((run, record)))
    assert calls == []
    assert again["scores"]["ais"]["algo"][0]["stl1"] == pytest.approx(ais["stl1"])


def test_bad_overrides_raise_config_error(tmp_path):
    path = tmp_path / "tiny_heads.yaml"
    path.write_text(EXPERIMENT)
    with pytest.raises(aislib.ConfigError, match="train.stepz"):
        aislib.run_experiment(str(path), overrides={"train.stepz": 5},
                              runs_dir=str(tmp_path / "runs"))


def test_experiment_runs_expands_variants_and_seeds_with_overrides(tmp_path):
    path = tmp_path / "tiny_heads.yaml"
    path.write_text(EXPERIMENT)
    runs = aislib.train.experiment_runs(str(path), ["experiment.seeds=[3,4]", "train.steps=9"])
    assert [variant for variant, _ in runs] == ["ais", "ais"]
    resolved = [config.to_json() for _, config in runs]
    assert [c["train"]["seed"] for c in resolved] == [3, 4]
    assert all(c["train"]["steps"] == 9 for c in resolved)
    with pytest.raises(aislib.ConfigError, match="train.stepz"):
        aislib.train.experiment_runs(str(path), {"train.stepz": 5})


def test_ais_run_checkpoint_loads_in_python_with_the_same_predictions_and_scores(tmp_path):
    """A run trained and scored by `ais run`: its best.ckpt predicts in Python what C++ predicts
    (1e-6), and Python scores it on the runner's own sets as the runner's table says."""
    import csv

    import torch

    from bindings_support import run_ais
    from test_bindings_checkpoint import cpp_forward

    path = tmp_path / "tiny_heads.yaml"
    path.write_text(EXPERIMENT)
    runs, results = tmp_path / "runs", tmp_path / "results"
    run_ais("run", path, "train.steps=6", "train.val_every=3", "--runs-dir", runs,
            "--results-dir", results, "--quiet")
    [ckpt] = list(runs.rglob("best.ckpt"))
    model = aislib.load_checkpoint(str(ckpt))
    config = aislib.train.run_config(str(ckpt.parent / "config.yaml"))
    data = aislib.train.load_training_data(config)
    assert data.schema == model.schema

    batch = aislib.train.training_batch(data, aislib.schedules.get("uniform", interval=6), 0,
                                        batch_size=2, window=32)
    keys = [torch.nonzero(k).flatten().tolist() for k in batch.masked.keymask]
    with torch.no_grad():
        mine = model(batch.target, keys=keys)
    theirs = cpp_forward(ckpt, batch.target, keys, tmp_path / "fwd")
    for name, t in theirs.items():
        assert torch.allclose(getattr(mine, name), t, rtol=0, atol=1e-6), name

    with open(results / "tiny_heads-default.csv") as f:
        # The provenance lines lead the file as "# key: value" comments.
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        table = {(r["model"], r["set"], r["metric"]): float(r["mean"]) for r in rows}
    for s in aislib.train.build_eval_sets(config, data):
        scores = aislib.eval.evaluate_sequences(s.sequences, model, data.schema)
        assert scores["stl1"] == pytest.approx(table[("ais", s.name, "stl1")], abs=2e-6)
        assert scores["npss"] == pytest.approx(table[("ais", s.name, "npss")], abs=2e-6)
        slerp = aislib.eval.evaluate_sequences(s.sequences, "slerp", data.schema)
        assert slerp["stl1"] == pytest.approx(table[("slerp", s.name, "stl1")], abs=2e-6)


def test_prepare_data_val_group_holds_out_whole_groups():
    character = aislib.data.SyntheticCharacter(pose_dim=48, min_frames=40, max_frames=60,
                                               character_seed=1)
    actions = ["Clap", "Jump", "Roll", "Run", "Sit", "Walk", "Wave", "Kick", "Punch"]
    clips = [character.generate_clip(f"{who}_{a}", 10 * i + j).clip
             for i, a in enumerate(actions) for j, who in enumerate(["Female", "Man"])]
    group = "_([A-Za-z]+)$"
    data = aislib.train.prepare_data(clips, 0.0, "_Walk$", 0.25, 0, 32, val_group=group)
    action = lambda i: data.clips[i].name.split("_")[1]
    train, val = {action(i) for i in data.train}, {action(i) for i in data.val}
    assert {action(i) for i in data.test} == {"Walk"}
    assert len(val) == 2 and len(data.val) == 4  # 2 of 8 actions, both characters
    assert not train & val and "Walk" not in train | val
    with pytest.raises(aislib.ConfigError, match="val_group '_\\(\\[' is not a regular expression"):
        aislib.train.prepare_data(clips, 0.0, "_Walk$", 0.25, 0, 32, val_group="_([")
