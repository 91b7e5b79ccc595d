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
    assert (tmp_path / "results" / "tiny_heads.md").read_text() == result["markdown"]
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
