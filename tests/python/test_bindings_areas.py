"""The other areas from Python: geometry, io, rig, data, schedules, baselines."""
import math

import pytest
import torch

import aislib
from bindings_support import data_dir

G = aislib.geometry


def test_geometry_conversions_and_fk():
    aa = torch.tensor([[0.0, 0.0, math.pi / 2], [0.3, -0.2, 0.1]], dtype=torch.float64)
    q = G.axis_angle_to_quat(aa)
    assert torch.allclose(q[0], torch.tensor([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)],
                                             dtype=torch.float64))
    m = G.quat_to_matrix(q)
    # 90 degrees about z takes x to y (column vectors).
    assert torch.allclose(m[0] @ torch.tensor([1.0, 0, 0], dtype=torch.float64),
                          torch.tensor([0, 1.0, 0], dtype=torch.float64), atol=1e-12)
    assert torch.allclose(G.sixd_to_quat(G.quat_to_sixd(q)), q, atol=1e-12)
    e = G.quat_to_euler(q, "ZYX")
    assert torch.allclose(G.euler_to_quat(e, "ZYX"), q, atol=1e-12)
    assert G.quat_to_matrix(q.float()).dtype == torch.float32
    # Two joints: the child sits 1 along x of a parent turned 90 degrees about z.
    local = torch.stack([q[0], torch.tensor([1.0, 0, 0, 0], dtype=torch.float64)])
    offsets = torch.tensor([[0.0, 0, 0], [1.0, 0, 0]], dtype=torch.float64)
    rot, pos = G.forward_kinematics(local, offsets, torch.tensor([0.0, 0, 5], dtype=torch.float64),
                                    [-1, 0])
    assert torch.allclose(pos[1], torch.tensor([0.0, 1, 5], dtype=torch.float64), atol=1e-12)
    with pytest.raises(ValueError, match=r"argument 'q': expected shape \[\.\.\., 4\], got \[2, 3\]"):
        G.quat_to_matrix(aa)
    with pytest.raises(ValueError, match=r"argument 'local_rotations': expected shape \[\.\.\., "
                                         r"J=3, 4\]"):
        G.forward_kinematics(local, offsets, torch.zeros(3, dtype=torch.float64), [-1, 0, 1])
    with pytest.raises(ValueError, match="order"):
        G.euler_to_quat(e, "ABC")


def test_bvh_round_trip_and_clip(tmp_path):
    path = data_dir() / "quaternius" / "Male_Casual" / "Man_Walk.bvh"
    bvh = aislib.io.read_bvh(str(path))
    motion = bvh.motion
    assert motion.shape == (bvh.num_frames, bvh.num_channels()) and motion.dtype == torch.float64
    out = tmp_path / "walk.bvh"
    aislib.io.write_bvh(bvh, str(out))
    again = aislib.io.read_bvh(str(out))
    assert [j.name for j in again.joints] == [j.name for j in bvh.joints]
    assert torch.allclose(again.motion, motion, atol=1e-4)
    clip = aislib.rig.clip_from_bvh(bvh, str(path))
    assert clip.pose.shape == (bvh.num_frames, clip.schema.pose_dim)
    # The clip's pose tensor is shared with C++, not copied.
    assert clip.pose.data_ptr() == clip.pose.data_ptr()
    positions = aislib.rig.joint_positions(clip)
    assert positions.shape == (bvh.num_frames, len(bvh.joints), 3)


def test_curves_and_data_loading():
    path = data_dir() / "quaternius" / "Male_Casual" / "Man_Walk.keys.json"
    curves = aislib.io.read_curves(str(path))
    assert curves.curves and curves.key_frames == sorted(set(curves.key_frames))
    first = curves.curves[0]
    k = first.keys[0]
    assert first.evaluate(k.frame) == pytest.approx(k.value)
    assert curves.sample().shape == (len(curves.curves), curves.num_frames())
    assert aislib.io.parse_curves(aislib.io.format_curves(curves), curves.source) == curves
    clips = aislib.data.load_clips([str(data_dir() / "quaternius" / "Male_Casual")],
                                   prefer="curves")
    assert len(clips) == 12 and all(c.production_keys for c in clips)
    windows = aislib.data.make_windows(clips, 32, 16)
    assert windows and all(w.start + 32 <= clips[w.clip].num_frames for w in windows)


def test_schema_normalizer_and_masking():
    schema = aislib.rig.RigSchema([
        aislib.rig.Controller("root", [aislib.rig.Attribute("translate",
                                                            aislib.rig.AttributeKind.translation),
                                       aislib.rig.Attribute("rotate",
                                                            aislib.rig.AttributeKind.rotation)]),
    ])
    assert schema.pose_dim == 9 and schema.rotation_offsets() == [3]
    assert aislib.rig.RigSchema.from_json(schema.to_json()) == schema
    poses = torch.randn(2, 10, 9)
    norm = aislib.rig.Normalizer.fit([poses[0], poses[1]], schema)
    assert torch.allclose(norm.denormalise(norm.normalise(poses)), poses, atol=1e-5)
    mb = aislib.rig.make_masked_batch(poses, keys=[[0, 4, 9], [0, 9]],
                                      lengths=torch.tensor([10, 7]))
    assert mb.s0.shape == (2, 10, 10)
    assert mb.keymask[1].nonzero().flatten().tolist() == [0, 6]  # lengths-1 is a keypose
    assert torch.equal(mb.p_prev[0, 5], poses[0, 4]) and torch.equal(mb.p_next[0, 5], poses[0, 9])
    assert float(mb.w[0, 5]) == pytest.approx(0.2)
    lin = aislib.eval.linear(mb)
    assert torch.allclose(lin[0, 5], 0.8 * poses[0, 4] + 0.2 * poses[0, 9], atol=1e-6)
    assert aislib.eval.slerp(mb, schema).shape == (2, 10, 9)
    assert aislib.eval.spline(mb).shape == (2, 10, 9)
    # Incoming tangents: the segment 4 -> 9 leaves key 4 along the secant from key 0.
    inc = aislib.eval.spline(mb, tangents="incoming")
    m0, m1 = (poses[0, 4] - poses[0, 0]) / 4, (poses[0, 9] - poses[0, 4]) / 5
    s = 0.2
    ref = ((2 * s**3 - 3 * s**2 + 1) * poses[0, 4] + (s**3 - 2 * s**2 + s) * 5 * m0
           + (-2 * s**3 + 3 * s**2) * poses[0, 9] + (s**3 - s**2) * 5 * m1)
    assert torch.allclose(inc[0, 5], ref, atol=1e-5)
    assert torch.allclose(aislib.eval.baseline("spline_incoming")(mb, schema), inc)
    with pytest.raises(ValueError, match="'auto', 'clamped', 'incoming' or 'blender'"):
        aislib.eval.spline(mb, tangents="cubic")
    assert aislib.eval.baseline("slerp")(mb, schema).shape == (2, 10, 9)


def test_schedules_by_name():
    dba = aislib.schedules.get("dba", level=2)
    assert dba.name == "dba" and not dba.deterministic
    pose = torch.cumsum(torch.randn(60, 6, generator=torch.Generator().manual_seed(0)), 0)
    keys = dba.select(pose, rng=aislib.schedules.Rng(1))
    assert keys[0] == 0 and keys[-1] == 59 and keys == sorted(set(keys))
    assert dba.select(pose, rng=1) == keys  # an int seed is the same stream
    assert aislib.schedules.get("uniform", interval=5).select(frames=21) == [0, 5, 10, 15, 20]
    r = aislib.schedules.get("random", ratio=0.9).select(frames=100, rng=3)
    assert len(r) == 10
    assert aislib.schedules.get("dba").deterministic
    assert aislib.schedules.lafan1_keys(20, 5) == list(range(10)) + list(range(15, 20))
    with pytest.raises(aislib.ConfigError, match="ratio"):
        aislib.schedules.get("random", ratio=1.5)
    # random_gap with its nested options: r = 0 keys everything but the one gap of 30.
    gap = aislib.schedules.get("random_gap", ratio=0.0, random_gap={"probability": 1.0, "min_gap": 30, "max_gap": 30})
    keys = gap.select(frames=65, rng=3)
    assert len(keys) == 35 and max(b - a - 1 for a, b in zip(keys, keys[1:])) == 30
    with pytest.raises(aislib.ConfigError, match="random_gap.max_gap"):
        aislib.schedules.get("random_gap", random_gap={"min_gap": 10, "max_gap": 5})
    with pytest.raises(ValueError, match="give pose"):
        dba.select()


def test_synthetic_generator():
    character = aislib.data.SyntheticCharacter(pose_dim=48, min_frames=40, max_frames=60)
    a = character.generate_clip("a", 7)
    b = character.generate_clip("a", 7)
    assert torch.equal(a.clip.pose, b.clip.pose)
    assert a.clip.pose.shape[1] == 48 == character.schema.pose_dim
    assert a.block_keys[0] == 0 and a.block_keys[-1] == a.clip.num_frames - 1
    with pytest.raises(TypeError, match="unknown argument 'pose_dims'"):
        aislib.data.SyntheticCharacter(pose_dims=48)
    with pytest.raises(aislib.ConfigError):
        aislib.data.SyntheticCharacter(pose_dim=10)


def test_edge_cases_raise_python_errors():
    with pytest.raises(ValueError, match="the normaliser is empty"):
        aislib.rig.Normalizer().normalise(torch.zeros(3, 6))
    with pytest.raises(ValueError, match="argument 'rng': a seed must be a non-negative integer"):
        aislib.schedules.get("random").select(frames=10, rng=-1)
    with pytest.raises(TypeError, match="SyntheticOptions"):
        aislib.data.SyntheticCharacter(pose_dim="x")
    with pytest.raises(aislib.DataError, match="needs the dense sequence"):
        aislib.schedules.get("dba").select(clip=aislib.rig.Clip())
    with pytest.raises(ValueError, match=r"argument 'batch.s0': expected a float32 tensor"):
        aislib.build_model({"rig": {"rotations": 1}}).forward_batch(aislib.rig.MaskedBatch())
    seq = aislib.eval.EvalSequence("a", torch.zeros(5, 6), [0, 4])
    schema = aislib.build_model({"rig": {"rotations": 1}}).schema
    with pytest.raises(ZeroDivisionError):  # a callable's own exception comes back as itself
        aislib.eval.evaluate_sequences([seq], lambda batch, s: 1 / 0, schema)
    with pytest.raises(aislib.DataError, match="another shape"):
        aislib.eval.evaluate_sequences([seq], lambda batch, s: torch.zeros(1), schema)
