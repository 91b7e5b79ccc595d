"""Metric parity: aislib.eval's STL1/NPSS/L2P/L2Q against independent NumPy code and against the
C++ evaluator run by the ais CLI on the same inputs."""
import importlib.util

import numpy as np
import pytest
import torch

import aislib
from bindings_support import REPO, data_dir, read_json, run_ais


def reference():
    spec = importlib.util.spec_from_file_location("metrics_reference",
                                                  REPO / "tests" / "metrics_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def stl1_numpy(pred, gt, keys, n):
    """The paper's STL1 from its definition, one sequence of n frames."""
    total = 0.0
    for a, b in zip(keys[:-1], keys[1:]):
        length = b - a
        best = None
        for delta in range(-length, length + 1):
            if a + delta < 0 or a + delta + length - 1 > n - 1:
                continue
            s = sum(np.abs(gt[a + j] - pred[a + delta + j]).sum() for j in range(length))
            best = s if best is None else min(best, s)
        total += best
    return total / n


def test_stl1_matches_its_definition_on_a_padded_batch():
    g = torch.Generator().manual_seed(5)
    pred = torch.randn(3, 20, 4, generator=g, dtype=torch.float64)
    gt = torch.randn(3, 20, 4, generator=g, dtype=torch.float64)
    lengths = torch.tensor([20, 14, 9])
    keys = [[0, 3, 9, 12, 19], [0, 5, 13], [0, 8]]
    got = aislib.eval.stl1(pred, gt, lengths=lengths, keys=keys)
    assert got.shape == (3,)
    for b in range(3):
        n = int(lengths[b])
        want = stl1_numpy(pred[b, :n].numpy(), gt[b, :n].numpy(), keys[b], n)
        assert float(got[b]) == pytest.approx(want, rel=1e-12)
    mask = torch.zeros(3, 20, dtype=torch.bool)
    for b, k in enumerate(keys):
        mask[b, k] = True
    assert torch.allclose(aislib.eval.stl1(pred, gt, mask, lengths), got, rtol=0, atol=1e-12)
    # Plain L1 is STL1's delta = 0 term with every frame.
    l1 = aislib.eval.l1(pred, gt, lengths)
    assert float(l1[1]) == pytest.approx(float((pred[1, :14] - gt[1, :14]).abs().sum() / 14))


def test_npss_l2p_l2q_match_the_numpy_reference():
    ref = reference()
    rng = np.random.default_rng(7)
    pred = rng.normal(size=(4, 30, 6))
    gt = rng.normal(size=(4, 30, 6))
    got = float(aislib.eval.npss(torch.from_numpy(pred), torch.from_numpy(gt)))
    assert got == pytest.approx(ref.npss(gt, pred), rel=1e-10)
    emd, weight = aislib.eval.npss_parts(torch.from_numpy(pred), torch.from_numpy(gt))
    assert float((emd * weight).sum() / weight.sum()) == pytest.approx(got, rel=1e-12)

    pp, gp = rng.normal(size=(3, 5, 4, 3)), rng.normal(size=(3, 5, 4, 3))
    mean, std = rng.normal(size=12), rng.uniform(0.5, 2, size=12)
    got = float(aislib.eval.l2p(*map(torch.from_numpy, (pp, gp, mean, std))))
    assert got == pytest.approx(ref.l2p(pp, gp, mean, std), rel=1e-10)
    pq, gq = rng.normal(size=(3, 5, 4, 4)), rng.normal(size=(3, 5, 4, 4))
    got = float(aislib.eval.l2q(torch.from_numpy(pq), torch.from_numpy(gq)))
    assert got == pytest.approx(ref.l2q(pq, gq), rel=1e-10)
    with pytest.raises(ValueError, match=r"argument 'mean': expected shape \[J3=12\]"):
        aislib.eval.l2p(*map(torch.from_numpy, (pp, gp, mean[:6], std)))


def test_lafan1_zero_velocity_from_python_primitives_equals_ais_eval(tmp_path):
    """L2P, L2Q and NPSS of Zero-V computed in Python (FK and metrics from aislib.geometry and
    aislib.eval on the benchmark's windows) equal the C++ evaluator's (ais eval --set lafan1)."""
    folder = data_dir() / "lafan1"
    out = tmp_path / "zerov.json"
    run_ais("eval", "--model", "baseline:zero_velocity", "--set", "lafan1", "--gaps", "5,15",
            "--data", folder, "--json", out)
    cli = {g["gap"]: g for g in read_json(out)["lafan1"]["gaps"]}

    bench = aislib.eval.load_lafan1(str(folder), gaps=[5, 15])
    assert bench.test_windows == read_json(out)["lafan1"]["test_windows"]
    quats, roots = bench.test_local_quats, bench.test_root_positions
    past = 10
    for gap in (5, 15):
        gt_q, gt_x = quats[:, past:past + gap], roots[:, past:past + gap]
        pr_q = quats[:, past - 1:past].expand_as(gt_q)
        pr_x = roots[:, past - 1:past].expand_as(gt_x)
        fk = aislib.geometry.forward_kinematics
        gq, gx = fk(gt_q, bench.offsets, gt_x, bench.parents)
        pq, px = fk(pr_q, bench.offsets, pr_x, bench.parents)
        l2p = float(aislib.eval.l2p(px, gx, bench.position_mean, bench.position_std))
        l2q = float(aislib.eval.l2q(pq, gq))
        npss = float(aislib.eval.npss(pq.flatten(-2), gq.flatten(-2)))
        assert l2p == pytest.approx(cli[gap]["l2p"], rel=1e-6)
        assert l2q == pytest.approx(cli[gap]["l2q"], rel=1e-6)
        assert npss == pytest.approx(cli[gap]["npss"], rel=1e-6)
    # The whole protocol through the binding gives the same numbers.
    for r in aislib.eval.evaluate_lafan1(bench, "zero_velocity"):
        assert r["l2p"] == pytest.approx(cli[r["gap"]]["l2p"], rel=1e-9)
        assert r["npss"] == pytest.approx(cli[r["gap"]]["npss"], rel=1e-9)
