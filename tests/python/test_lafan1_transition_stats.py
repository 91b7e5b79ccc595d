"""The transition diagnostics of scripts/lafan1_transition_stats.py: the smoothing keeps keyposes
and a linear transition, the motion record measures a known excursion, the Python FK composes the
parent chain and reproduces the benchmark's Zero-V NPSS, and the DC share of known signals."""
import types

import torch

import aislib
from bindings_support import data_dir

from script_support import load_script

stats = load_script("lafan1_transition_stats")


def batch_with_gap(n_frames, first, last, dim):
    """A MaskedBatch stand-in: s0 [1, N, D+1] with the mask bit 1 on frames first..last."""
    s0 = torch.zeros(1, n_frames, dim + 1)
    s0[0, first:last + 1, -1] = 1
    return types.SimpleNamespace(s0=s0)


def predictor(output):
    inner = lambda batch, schema=None: output.clone()
    inner.schema, inner.normalizer = "rig", "stats"
    return inner


def test_smoothing_keeps_keys_and_straight_lines_and_damps_jitter():
    n, d = 20, 3
    batch = batch_with_gap(n, 5, 14, d)
    line = torch.linspace(0, 1, n).unsqueeze(1).repeat(1, d).unsqueeze(0)
    smooth = stats.smoothed(predictor(line), 5)
    assert smooth.schema == "rig" and smooth.normalizer == "stats"
    torch.testing.assert_close(smooth(batch), line)  # a moving average leaves a line in place
    jitter = line.clone()
    jitter[0, 5:15:2] += 0.5
    out = stats.smoothed(predictor(jitter), 5)(batch)
    torch.testing.assert_close(out[0, :5], jitter[0, :5])  # keyposes untouched
    torch.testing.assert_close(out[0, 15:], jitter[0, 15:])
    rough = lambda x: (x[0, 7:14, 0] - 2 * x[0, 6:13, 0] + x[0, 5:12, 0]).abs().mean()  # |second difference|
    assert rough(out) < 0.25 * rough(jitter)
    assert torch.equal(stats.smoothed(predictor(jitter), 1)(batch), jitter)


def test_motion_records_power_and_distance_from_the_line_between_the_keys():
    n, d = 12, 2
    batch = batch_with_gap(n, 3, 8, d)  # keys 2 and 9 bound the six missing frames
    out = torch.zeros(1, n, d)
    out[0, 3:9, 0] = 2.0  # a plateau of 2 between keys at 0: |pred - line| = 2 on one of 2 numbers
    rows = []
    stats.motion(predictor(out), rows)(batch)
    assert len(rows) == 1
    gap, power, off_line = rows[0]
    assert gap == 6
    assert power == 0.0  # constant over the transition
    assert abs(off_line - 1.0) < 1e-6


def test_global_quaternions_compose_along_the_chain():
    half_turn_z = torch.tensor([0.7071067811865476, 0.0, 0.0, 0.7071067811865476])  # 90° about z
    local = half_turn_z.expand(1, 3, 4)  # three joints in a chain, each turned 90°
    glob = stats.global_quats(local, [-1, 0, 1])
    torch.testing.assert_close(glob[0, 0], half_turn_z)
    torch.testing.assert_close(glob[0, 1], torch.tensor([0.0, 0.0, 0.0, 1.0]), atol=1e-7, rtol=0)  # 180°
    torch.testing.assert_close(glob[0, 2], torch.tensor([-0.7071067811865476, 0.0, 0.0, 0.7071067811865476]))


def test_dc_share_is_one_for_a_frozen_signal_and_zero_for_a_zero_mean_wave():
    t = torch.arange(32, dtype=torch.float64)
    frozen = torch.full((2, 32, 3), 0.7)
    assert abs(stats.dc_share(frozen) - 1.0) < 1e-12
    wave = torch.cos(2 * torch.pi * 3 * t / 32).reshape(1, 32, 1)
    assert stats.dc_share(wave) < 1e-12


def test_global_quaternions_give_the_benchmark_zero_velocity_npss():
    # Holding the last context frame, scored with our Python FK and aislib's NPSS, equals the
    # C++ benchmark's Zero-V row: both paths read the same global quaternions.
    bench = aislib.eval.load_lafan1(str(data_dir() / "lafan1"), gaps=[15])
    reference = aislib.eval.evaluate_lafan1(bench, "zero_velocity")[0]["npss"]
    glob = stats.global_quats(bench.test_local_quats, list(bench.parents))
    truth = glob[:, 10:25].flatten(2)
    held = glob[:, 9:10].expand(-1, 15, -1, -1).flatten(2)
    assert abs(aislib.eval.npss(held.float(), truth.float()).item() - reference) < 1e-5
