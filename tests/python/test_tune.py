"""`ais tune` / python3 -m aislib.tune end to end on a tiny config: the study in its SQLite file,
intermediate scores and pruning, best.yaml retrained bit for bit, resuming after SIGKILL."""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import optuna

from bindings_support import ais_binary, read_json, run_ais

EXPERIMENT = """
experiment:
  name: tiny_tune
  seeds: [0]
  scale: quick
  scales: {{quick: []}}
  variants: {{ais: [model.head.name=ais]}}
data:
  source: generated
  generator: {{hours: 0.03, pose_dim: 48, seed: 2, style: studio}}
  window: 32
  eval_window: 32
  eval_stride: 32
  test_fraction: 0.2
  val_fraction: 0.2
model:
  encoder: {{name: bilstm, bilstm: {{layers: 1, hidden: 8}}}}
  head: {{name: ais, mlp: {{depth: 2, width: 8}}}}
schedule: {{name: dba}}
train:
  steps: {steps}
  batch_size: 4
  val_every: {val_every}
  log_every: {val_every}
  threads: 1
  workers: 1
  optim: {{warmup_steps: 2}}
eval: {{sets: [algo], batch_size: 8}}
tune:
  trials: 4
  sampler: {{name: {sampler}, seed: 0}}
  pruner: {{name: median, startup_trials: 1}}
  space:
    train.optim.lr: {{type: float, low: 1.0e-4, high: 1.0e-1, log: true}}
    model.head.mlp.width: {{type: categorical, choices: [8, 16]}}
"""

ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", AISLIB_LOG="warn")


def write_experiment(folder: pathlib.Path, steps=8, val_every=2, sampler="tpe") -> pathlib.Path:
    path = folder / "tiny_tune.yaml"
    path.write_text(EXPERIMENT.format(steps=steps, val_every=val_every, sampler=sampler))
    return path


def load_study(runs: pathlib.Path):
    db = runs / "tiny_tune" / "quick" / "tune" / "study.db"
    assert db.is_file(), "the study is not in the runs folder"
    return optuna.load_study(study_name="tiny_tune-quick-ais", storage=f"sqlite:///{db}")


def val_scores(run_dir: pathlib.Path):
    """[(step, val_stl1)] of a run's metrics.jsonl."""
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [(r["step"], r["val_stl1"]) for r in records if "val_stl1" in r]


def test_search_end_to_end_and_best_yaml_retrains_bit_identically(tmp_path):
    exp = write_experiment(tmp_path)
    runs, results = tmp_path / "runs", tmp_path / "results"
    run_ais("tune", exp, "--trials", "4", "--jobs", "2", "--runs-dir", runs, "--results-dir", results,
            "--quiet")
    study = load_study(runs)
    trials = study.get_trials()
    assert sorted(t.number for t in trials) == [0, 1, 2, 3]
    states = {t.state for t in trials}
    assert states <= {optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED}
    assert optuna.trial.TrialState.COMPLETE in states
    run_dirs = {t.user_attrs["run_dir"] for t in trials}
    assert len(run_dirs) == 4
    for t in trials:
        run_dir = pathlib.Path(t.user_attrs["run_dir"])
        scores = val_scores(run_dir)
        # Every validation of the run reached the pruner, with the logged value itself.
        assert t.intermediate_values, f"trial {t.number} reported no intermediate value"
        assert sorted(t.intermediate_values.items()) == scores[:len(t.intermediate_values)]
        assert read_json(run_dir / "config.json")["train"]["seed"] == 0
        if t.state == optuna.trial.TrialState.COMPLETE:
            assert [s for s, _ in scores] == [2, 4, 6, 8]
            assert t.value == min(v for _, v in scores)
            assert (run_dir / "done").is_file()

    md = (results / "tiny_tune-quick-tune.md").read_text()
    best = study.best_trial
    assert f"Best: trial {best.number}, stl1 {best.value!r}" in md
    assert "Top 10:" in md and "revision: " in md and "wall time: " in md and "machine: " in md
    assert "written by: `ais tune " in md
    assert "Parameter importances" in md
    folder = results / "tiny_tune-quick-tune"
    png = (folder / "history-ais.png").read_bytes()
    assert png.startswith(b"\x89PNG")

    # best.yaml is an override file of `ais run`: retrained with the same seed, the run's
    # validation score is the best trial's, bit for bit.
    best_yaml = folder / "best.yaml"
    text = best_yaml.read_text()
    assert f'"train.optim.lr={best.params["train.optim.lr"]!r}"' in text
    run_ais("run", exp, best_yaml, "--runs-dir", tmp_path / "again", "--results-dir",
            tmp_path / "again_results", "--quiet")
    retrained = tmp_path / "again" / "tiny_tune-tuned" / "quick" / "ais" / "seed0"
    scores = val_scores(retrained)
    assert min(v for _, v in scores) == best.value
    assert scores == val_scores(pathlib.Path(best.user_attrs["run_dir"]))


def test_search_resumes_after_sigkill_without_losing_or_repeating_a_trial(tmp_path):
    exp = write_experiment(tmp_path, steps=300, val_every=30, sampler="random")
    runs = tmp_path / "runs"
    cmd = [str(ais_binary()), "tune", str(exp), "--trials", "3", "--jobs", "1", "--runs-dir",
           str(runs), "--results-dir", str(tmp_path / "results"), "--quiet"]
    driver = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    first = runs / "tiny_tune" / "quick" / "tune" / "ais" / "trial_0000"
    deadline = time.monotonic() + 240
    # Killed while its first trial trains: after a validation, before the end.
    while not (first / "metrics.jsonl").is_file() or not val_scores(first):
        assert driver.poll() is None, driver.stderr.read().decode()
        assert time.monotonic() < deadline, "the first trial never validated"
        time.sleep(0.05)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    before = load_study(runs).get_trials()
    assert len(before) == 1 and before[0].state == optuna.trial.TrialState.RUNNING
    assert not (first / "done").exists(), "the trial finished before the driver was killed"

    run_ais(*cmd[1:], timeout=600, env={"AISLIB_LOG": "info"})
    # The killed driver's trainer saved a checkpoint on its way out (SIGTERM from the dying
    # driver), and the next driver's trainer went on from it.
    log = (first / "train.log").read_text()
    assert "training interrupted at step" in log
    assert "resuming" in log and "from step" in log
    after = load_study(runs).get_trials()
    assert sorted(t.number for t in after) == [0, 1, 2]
    assert all(t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
               for t in after)
    resumed = next(t for t in after if t.number == 0)
    assert resumed.params == before[0].params
    assert resumed.user_attrs["run_dir"] == str(first)
    # Its run continued where it stopped: one record per validation step, in order, and the
    # values reported before the kill are the run's.
    scores = val_scores(first)
    steps = [s for s, _ in scores]
    assert steps == sorted(set(steps))
    assert dict(scores).items() >= before[0].intermediate_values.items()
    assert (first / "checkpoints").is_dir()
    assert len({t.user_attrs["run_dir"] for t in after}) == 3


def test_bad_tune_block_reports_every_problem_and_exits_4(tmp_path):
    exp = write_experiment(tmp_path)
    text = exp.read_text().replace("  trials: 4", "  trails: 4").replace("name: tpe", "name: grd")
    text = text.replace("low: 1.0e-4, high: 1.0e-1", "low: 1.0e-1, high: 1.0e-4")
    exp.write_text(text)
    r = subprocess.run([sys.executable, "-m", "aislib.tune", str(exp), "--runs-dir", str(tmp_path)],
                       env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 4, r.stderr
    assert "3 problems" in r.stderr
    for needle in ("tune.trails", "did you mean 'trials'", "tune.sampler.name", "unknown sampler 'grd'",
                   "tune.space.train.optim.lr.high", "empty range"):
        assert needle in r.stderr
    assert not (tmp_path / "tiny_tune").exists(), "nothing is started for a bad block"
