"""A Python callable scored on LaFAN1 is a baseline (raw poses of the benchmark's rig) unless it
declares the rig and normaliser it works in; a wrapper around a checkpoint's Predictor that copies
them scores exactly as the checkpoint does."""
import torch

import aislib
from bindings_support import TINY_MODEL, data_dir


def test_a_wrapper_that_declares_schema_and_normalizer_scores_as_its_checkpoint(tmp_path):
    folder = data_dir() / "lafan1"
    bench = aislib.eval.load_lafan1(str(folder), gaps=[5])
    clip = aislib.rig.clip_from_bvh(aislib.io.read_bvh(str(folder / "dance1_subject1.bvh")))
    schema = clip.schema
    pose = aislib.rig.make_root_relative(clip.pose, schema, clip.root_controller)
    normalizer = aislib.rig.Normalizer.fit([pose], schema)
    torch.manual_seed(0)
    model = aislib.build_model(TINY_MODEL, schema=schema)
    ckpt = tmp_path / "lafan1.ckpt"
    aislib.save_checkpoint(str(ckpt), model, normalizer)

    reference = aislib.eval.evaluate_lafan1(bench, str(ckpt))
    inner = aislib.eval.Predictor(str(ckpt))
    calls = []

    def wrapper(batch, schema=None):
        calls.append(batch.s0.shape)
        return inner(batch, schema)

    wrapper.schema = inner.schema
    wrapper.normalizer = inner.normalizer
    wrapped = aislib.eval.evaluate_lafan1(bench, wrapper)
    assert calls, "the wrapper was not called"
    assert wrapped[0]["windows"] == reference[0]["windows"]
    for metric in ("l2p", "l2q", "npss"):
        assert wrapped[0][metric] == reference[0][metric]

    # Without the attributes the same callable is fed raw poses: a different (wrong) score.
    del wrapper.schema, wrapper.normalizer
    raw = aislib.eval.evaluate_lafan1(bench, wrapper)
    assert raw[0]["l2p"] != reference[0]["l2p"]
