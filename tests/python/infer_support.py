"""Shared by the in-betweening tests: paths, the `ais` binary, and tiny checkpoints trained once
per pytest session with `ais train` (a few seconds each)."""
import os
import shutil
import subprocess
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DATA = os.path.abspath(os.path.join(ROOT, "..", "shared", "data"))
BUILD = os.environ.get("AISLIB_BUILD_DIR", os.path.join(ROOT, "build"))
AIS = os.path.join(BUILD, "apps", "ais")
BUILD_PYTHON = os.path.join(BUILD, "python")
WORK = tempfile.mkdtemp(prefix="aislib_infer_tests_")

_checkpoints = {}


def data(*parts):
    path = os.path.join(DATA, *parts)
    assert os.path.exists(path), f"shared data missing: {path} (expected ../shared/data beside the checkout)"
    return path


def ais(*args, check=True):
    assert os.path.isfile(AIS), f"build the ais tool first ({AIS} is missing)"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", AISLIB_LOG="warn")
    proc = subprocess.run([AIS, *args], capture_output=True, text=True, env=env, timeout=300)
    if check and proc.returncode != 0:
        raise AssertionError(f"ais {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


TINY = """defaults: {base}
data:
  source: files
  paths: [{paths}]
  test_pattern: "{test_pattern}"
  test_fraction: 0.0
  window: {window}
  eval_window: {window}
  eval_stride: {window}
model:
  encoder: {{name: bilstm, bilstm: {{layers: 1, hidden: 16}}}}
  head: {{name: ais, mlp: {{depth: 2, width: 32, activation: relu}}}}
schedule: {{name: random, ratio: 0.8}}
train:
  steps: {steps}
  batch_size: 4
  val_every: {steps}
  log_every: 10
  optim: {{warmup_steps: 5}}
"""


def tiny_checkpoint(name, paths, window=24, steps=30, test_pattern=""):
    """best.ckpt of a tiny AIS-BiLSTM trained with `ais train` on `paths`."""
    if name in _checkpoints:
        return _checkpoints[name]
    run = os.path.join(WORK, "run_" + name)
    cfg = os.path.join(WORK, name + ".yaml")
    with open(cfg, "w") as f:
        f.write(TINY.format(base=os.path.join(ROOT, "experiments", "base.yaml"),
                            paths=", ".join(paths), window=window, steps=steps, test_pattern=test_pattern))
    shutil.rmtree(run, ignore_errors=True)
    ais("train", "--config", cfg, "--run-dir", run, "--quiet")
    ckpt = os.path.join(run, "best.ckpt")
    assert os.path.isfile(ckpt), os.listdir(run)
    _checkpoints[name] = ckpt
    return ckpt


def cut_bvh(src, dst, frames):
    """The first `frames` frames of a BVH file (a derived copy in the test's temporary folder)."""
    with open(src) as f:
        lines = f.read().splitlines()
    m = next(i for i, l in enumerate(lines) if l.strip().startswith("Frames:"))
    out = lines[:m] + [f"Frames: {frames}", lines[m + 1]] + lines[m + 2:m + 2 + frames]
    with open(dst, "w") as f:
        f.write("\n".join(out) + "\n")
    return dst


def lafan1_checkpoint():
    return tiny_checkpoint("lafan1", [data("lafan1", "ground1_subject5.bvh")], window=32, steps=30)


def quaternius_checkpoint():
    return tiny_checkpoint("quaternius", [data("quaternius", "Male_Casual")], window=16, steps=40,
                           test_pattern="Standing")
