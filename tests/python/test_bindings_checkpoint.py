"""Checkpoints interoperate with the CLI, and a forward from Python equals the same forward in
C++: a checkpoint saved from Python is scored by `ais eval` exactly as Python scores it, and one
trained by `ais train` predicts in Python what build/bindings/aislib_forward (C++, no Python)
predicts."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
import torch

import aislib
from bindings_support import REPO, TINY_MODEL, read_json, run_ais, tiny_dataset


def forward_binary() -> pathlib.Path:
    p = pathlib.Path(os.environ.get("AISLIB_FORWARD_BINARY",
                                    REPO / "build" / "bindings" / "aislib_forward"))
    assert p.is_file(), f"{p} is missing (built with -DAISLIB_BUILD_PYTHON=ON)"
    return p


def cpp_forward(checkpoint, poses, keys, folder: pathlib.Path):
    """The checkpoint's outputs computed by C++ alone."""
    folder.mkdir(parents=True, exist_ok=True)
    b, n, d = poses.shape
    (folder / "input.json").write_text(json.dumps({"B": b, "N": n, "D": d, "keys": keys}))
    poses.contiguous().numpy().astype(np.float32).tofile(folder / "poses.f32")
    r = subprocess.run([str(forward_binary()), str(checkpoint), str(folder)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = {}
    for name in ("p_pred", "alpha", "beta", "p_interp", "p_synth"):
        f = folder / f"{name}.f32"
        if f.exists():
            out[name] = torch.from_numpy(np.fromfile(f, dtype=np.float32).reshape(b, n, d))
    return out


def eval_sequences(clips, held_out, schema, normalizer, kind):
    """The sequences ais eval scores (whole held-out clips, root-relative, normalised)."""
    es = aislib.schedules.make_eval_set(kind, clips, held_out, normalizer, ratio=0.9, seed=1234)
    seqs = []
    for c, keys in zip(es.clips, es.keys):
        clip = clips[c]
        pose = aislib.rig.make_root_relative(clip.pose, schema, clip.root_controller)
        seqs.append(aislib.eval.EvalSequence(clip.name + "@0", normalizer.normalise(pose), keys))
    return seqs


def test_python_checkpoint_scores_the_same_in_ais_eval(tmp_path):
    folder = tmp_path / "data"
    tiny_dataset(folder, clips=8, pose_dim=48)
    clips = aislib.data.read_synthetic_dataset(str(folder)).clips
    schema = clips[0].schema
    split = aislib.data.split_by_fraction(clips, 0.4, 0)
    assert split.test and split.train
    normalizer = aislib.rig.Normalizer.fit(
        [aislib.rig.make_root_relative(clips[i].pose, schema, clips[i].root_controller)
         for i in split.train], schema)

    # A model trained a little from Python (torch.optim on the C++ parameters), then saved.
    torch.manual_seed(0)
    model = aislib.build_model(TINY_MODEL, schema=schema)
    dba = aislib.schedules.get("dba", level=2)
    data = aislib.train.prepare_data(clips, 0.4, "", 0.0, 0, 32)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    model.train()
    for step in range(5):
        b = aislib.train.training_batch(data, dba, step, seed=0, batch_size=4, window=32)
        loss = (model.forward_batch(b.masked).p_pred - b.target).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    ckpt = tmp_path / "python.ckpt"
    aislib.save_checkpoint(str(ckpt), model, normalizer, metadata={"from": "python"})

    out = tmp_path / "eval.json"
    printed = run_ais("eval", "--model", ckpt, "--set", "algo,rand,prod", "--data", folder,
                      "--test-fraction", "0.4", "--seed", "0", "--json", out).stdout
    cli = read_json(out)["sets"]

    loaded = aislib.load_checkpoint(str(ckpt))
    assert loaded.metadata == {"from": "python"}
    assert torch.equal(loaded.normalizer.scale, normalizer.scale)
    for kind in ("algo", "rand", "prod"):
        seqs = eval_sequences(clips, split.test, schema, normalizer, kind)
        assert len(seqs) == cli[kind]["sequences"]
        # Python forward and Python-side metrics, one sequence at a time.
        stl1, l1, emd_w, w = [], [], 0.0, 0.0
        with torch.no_grad():
            for s in seqs:
                gt = s.pose[None]
                pred = model(gt, keys=[s.keys]).p_pred
                stl1.append(float(aislib.eval.stl1(pred, gt, keys=[s.keys])[0]))
                l1.append(float(aislib.eval.l1(pred, gt)[0]))
                emd, weight = aislib.eval.npss_parts(pred, gt)
                emd_w += float((emd.double() * weight.double()).sum())
                w += float(weight.double().sum())
        assert np.mean(stl1) == pytest.approx(cli[kind]["stl1"], rel=1e-5, abs=1e-7)
        assert np.mean(l1) == pytest.approx(cli[kind]["l1"], rel=1e-5, abs=1e-7)
        assert emd_w / w == pytest.approx(cli[kind]["npss"], rel=1e-4, abs=1e-8)
        # The evaluator through the binding batches as ais eval does: the same numbers.
        scores = aislib.eval.evaluate_sequences(seqs, loaded)
        for metric in ("stl1", "npss", "l1"):
            assert scores[metric] == pytest.approx(cli[kind][metric], rel=1e-6, abs=1e-9)
        assert scores["frames"] == cli[kind]["frames"]
        # The controllers' parts of STL1, largest first, add up to it; ais eval prints the first.
        parts = cli[kind]["stl1_by_controller"]
        mine = scores["stl1_by_controller"]
        assert sorted(p["controller"] for p in parts) == sorted(p["controller"] for p in mine)
        assert parts[0]["stl1"] == pytest.approx(mine[0]["stl1"], rel=1e-6, abs=1e-9)
        assert sum(p["stl1"] for p in parts) == pytest.approx(cli[kind]["stl1"], rel=1e-9)
        assert all(a["stl1"] >= b["stl1"] for a, b in zip(parts, parts[1:]))
        assert sum(p["share"] for p in parts) == pytest.approx(1.0)
        top = parts[0]
        assert f"largest part of STL1: {top['controller']} {top['stl1']:.4f} " \
               f"({100 * top['share']:.1f} %)" in printed


TRAIN_YAML = """
name: tiny
data:
  source: generated
  generator: {hours: 0.03, pose_dim: 48, seed: 2, style: studio}
  window: 32
  eval_window: 32
  eval_stride: 32
  test_fraction: 0.2
  val_fraction: 0.2
model:
  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 16}}
  head: {name: ais, mlp: {depth: 2, width: 32}}
schedule: {name: dba, augmentation: 2}
train:
  steps: 12
  batch_size: 4
  val_every: 6
  log_every: 3
  workers: 1
  optim: {warmup_steps: 2}
eval:
  sets: [algo]
"""


def test_ais_train_checkpoint_predicts_identically_in_python(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(TRAIN_YAML)
    run = tmp_path / "run"
    run_ais("train", "--config", cfg, "--run-dir", run, "--quiet")
    ckpt = run / "best.ckpt"
    model = aislib.load_checkpoint(str(ckpt))
    assert not model.training and model.normalizer is not None
    assert model.pose_dim == model.schema.pose_dim

    # Real windows of the run's data, keyposes from DBA with augmentation.
    data = aislib.train.load_training_data(str(cfg))
    assert data.schema == model.schema
    batch = aislib.train.training_batch(data, aislib.schedules.get("dba", level=2), 0,
                                        batch_size=3, window=32)
    poses = batch.target
    keys = [torch.nonzero(k).flatten().tolist() for k in batch.masked.keymask]
    with torch.no_grad():
        mine = model(poses, keys=keys)
    theirs = cpp_forward(ckpt, poses, keys, tmp_path / "fwd")
    assert set(theirs) == {"p_pred", "alpha", "beta", "p_interp", "p_synth"}
    for name, t in theirs.items():
        assert torch.allclose(getattr(mine, name), t, rtol=0, atol=1e-6), name
    assert float(mine.p_pred.abs().max()) > 0


def test_python_training_through_the_cpp_trainer_with_a_callback(tmp_path):
    records = []
    cfg = aislib.train.run_config(TRAIN_YAML, {"train.steps": 6, "train.val_every": 3})
    result = aislib.train.train(cfg, run_dir=str(tmp_path / "run"), on_log=records.append)
    assert result["finished"] and result["step"] == 6
    steps = [r for r in records if "loss" in r]
    assert steps and all(isinstance(r["loss"], float) for r in steps)
    metrics = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text()
               .splitlines()]
    assert records == metrics
    model = aislib.load_checkpoint(result["best_checkpoint"])
    assert model.head_name == "ais"

    def boom(record):
        raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        aislib.train.train(cfg, run_dir=str(tmp_path / "run2"), on_log=boom)
