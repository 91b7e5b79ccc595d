"""scripts/lafan1_reference.py: the independent Bi-LSTM's interpolation follows its definition, and
untrained (offset 0) it scores exactly as the benchmark's linear interpolation through the same scorer."""
import types

import pytest
import torch

import aislib

from script_support import ROOT, load_script

LAFAN1 = ROOT.parent / "shared" / "data" / "lafan1"


def test_lerp_between_keyframes_by_hand():
    ref = load_script("lafan1_reference")
    pose = torch.tensor([[0.0, 9.0, 9.0, 9.0, 4.0, 9.0, 6.0]]).unsqueeze(-1)  # keys at 0, 4, 6
    known = torch.tensor([[True, False, False, False, True, False, True]])
    got = ref.lerp_keyframes(pose * known.unsqueeze(-1), known).squeeze()
    assert got.tolist() == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


@pytest.fixture(scope="module")
def lafan1():
    assert LAFAN1.is_dir(), f"shared data missing: {LAFAN1}"
    aislib.set_log_level("error")
    data = aislib.train.prepare_data(aislib.data.load_clips([str(LAFAN1)]), 0.05, "subject5", 0.05, 0, 65)
    return data, aislib.eval.load_lafan1(str(LAFAN1), [5, 30])


@pytest.mark.parametrize("head,depth", [("reference", 1), ("reference", 2), ("interp_offset", 2)])
def test_untrained_model_is_the_linear_interpolation(lafan1, head, depth):
    ref = load_script("lafan1_reference")
    data, bench = lafan1
    args = types.SimpleNamespace(hidden=8, layers=1,
                                 lr=1e-3, steps=0, min_gap=5, max_gap=30, batch=4)
    windows = ref.training_windows(data, 41, 400)
    scores, _ = ref.train_and_score(args, 0, data, windows, bench, head, depth)
    linear = aislib.eval.evaluate_lafan1(bench, "linear")
    slerp = aislib.eval.evaluate_lafan1(bench, "slerp")
    for got, want, other in zip(scores, linear, slerp):
        assert got["gap"] == want["gap"]
        assert got["l2p"] == pytest.approx(want["l2p"], rel=1e-6)
        assert got["l2q"] == pytest.approx(want["l2q"], rel=1e-6)
        assert abs(want["l2p"] - other["l2p"]) > 1e-4  # linear 6D is not SLERP: the check can fail


def test_aislib_bilstm_is_torch_lstm_at_the_lafan1_shapes(lafan1):
    """The reference and aislib rows differ in their encoders' code only: at hidden 64 (the panel
    kernels of the quick scale, which the C++ test covers at 16 and 24) aislib's Bi-LSTM + a
    linear head gives what torch.nn.LSTM does with the same weights."""
    data, _ = lafan1
    hidden, D = 64, data.schema.pose_dim
    model = aislib.models.build_model(
        {"encoder": {"name": "bilstm", "bilstm": {"hidden": hidden, "layers": 2}},
         "head": {"name": "direct", "mlp": {"depth": 1}}, "enforce_keyposes": False}, data.schema)
    params = dict(model.named_parameters())
    torch.manual_seed(0)
    pose = torch.randn(5, 56, D) * 0.3
    known = torch.zeros(5, 56, dtype=torch.bool)
    known[:, :10] = True
    known[:, -1] = True
    with torch.no_grad():
        got = model.forward(pose, known).p_pred
        k = known.float().unsqueeze(-1)
        x = torch.cat([pose * k, 1 - k], -1)
        for layer in range(2):
            outs = []
            for direction, flip in (("forward", False), ("backward", True)):
                lstm = torch.nn.LSTM(x.shape[-1], hidden, batch_first=True)
                for name in ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0"):
                    getattr(lstm, name).copy_(params[f"encoder.{direction}_lstm.{layer}.{name}"])
                seq = torch.flip(x, [1]) if flip else x
                out = lstm(seq)[0]
                outs.append(torch.flip(out, [1]) if flip else out)
            x = torch.cat(outs, -1)
        want = torch.nn.functional.linear(x, params["head.mlp_synth.layers.0.weight"],
                                          params["head.mlp_synth.layers.0.bias"])
    assert (got - want).abs().max().item() < 1e-5


def test_set_facing_frame_turns_the_root_to_face_x(lafan1):
    """After set_facing_frame(9) every window's root faces +X at frame 9: its local +Y axis, rotated
    by the root rotation (6D: the rotation matrix's first two columns), lies along +X on the ground."""
    data, _ = lafan1
    clip = data.train[0]
    assert data.facing_frame == -1
    rot = data.schema.slice("Hips", "rotate").offset

    def forward_at_9(d, start):
        p = d.normalizer.denormalise(aislib.train.window_pose(d, clip, start, 65))
        six = p[9, rot:rot + 6].double()
        a, b = six[0:3], six[3:6]  # columns R e_x, R e_y (Gram-Schmidt on a unit-norm input)
        y = b - (a / a.norm()).dot(b) * (a / a.norm())
        f = torch.stack([y[0], y[2]])
        return f / f.norm()

    before = [forward_at_9(data, s) for s in (0, 100, 200)]
    assert any(abs(f[0].item() - 1.0) > 0.1 for f in before)  # they faced elsewhere
    aislib.train.set_facing_frame(data, 9, 65)
    try:
        assert data.facing_frame == 9
        for s in (0, 100, 200):
            assert forward_at_9(data, s).tolist() == pytest.approx([1.0, 0.0], abs=1e-4)
    finally:
        aislib.train.set_facing_frame(data, -1, 65)
