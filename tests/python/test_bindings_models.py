"""aislib.models from Python: build from a dict/YAML, forward shapes, parameters that are the C++
tensors (torch.optim and autograd reach the C++ model), and argument checks."""
import gc

import pytest
import torch

import aislib
from bindings_support import TINY_MODEL

RIG = {"rotations": 2, "translations": 1}  # D = 15


def tiny(head="ais", **extra):
    cfg = {"rig": RIG, **TINY_MODEL, **extra}
    cfg["head"] = dict(cfg["head"], name=head)
    torch.manual_seed(0)
    return aislib.build_model(cfg)


def batch(b=2, n=12, d=15, seed=1):
    g = torch.Generator().manual_seed(seed)
    poses = torch.randn(b, n, d, generator=g)
    keymask = torch.zeros(b, n, dtype=torch.bool)
    keymask[:, ::4] = True
    return poses, keymask


def test_build_from_dict_forward_shapes_and_diagnostics():
    model = tiny()
    assert model.pose_dim == 15 and model.head_name == "ais" and model.encoder_name == "bilstm"
    poses, keymask = batch()
    out = model(poses, keymask)
    for name in ("p_pred", "alpha", "beta", "p_interp", "p_synth"):
        t = getattr(out, name)
        assert isinstance(t, torch.Tensor) and t.shape == (2, 12, 15), name
        assert t.dtype == torch.float32
    assert float(out.alpha.min()) >= 0 and float(out.alpha.max()) <= 1
    assert float(out.beta.min()) >= 0 and float(out.beta.max()) <= 1
    # Keyposes are written back (enforce_keyposes defaults on).
    assert torch.equal(out.p_pred[keymask], poses[keymask])
    # keys= gives the same batch as keymask=.
    keys = [torch.nonzero(k).flatten().tolist() for k in keymask]
    with torch.no_grad():
        again = model(poses, keys=keys)
    assert torch.equal(again.p_pred, out.p_pred)


def test_heads_without_diagnostics_return_none():
    out = tiny("direct")(*batch())
    assert out.p_pred.shape == (2, 12, 15)
    assert out.alpha is None and out.beta is None


def test_build_from_yaml_string_matches_dict():
    yaml = """
model:
  rig: {rotations: 2, translations: 1}
  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 16}}
  head: {name: ais, mlp: {depth: 2, width: 32}}
"""
    torch.manual_seed(0)
    a = aislib.build_model(yaml)
    b = tiny()
    assert a.config == b.config
    assert [n for n, _ in a.named_parameters()] == [n for n, _ in b.named_parameters()]
    for (_, p), (_, q) in zip(a.named_parameters(), b.named_parameters()):
        assert torch.equal(p, q)


def test_config_errors_list_every_problem():
    with pytest.raises(aislib.ConfigError) as e:
        aislib.build_model({"rig": RIG, "head": {"name": "aiss"},
                            "encoder": {"bilstm": {"layers": 0}}})
    paths = [i["path"] for i in e.value.issues]
    assert any(p.endswith("head.name") for p in paths), paths
    assert any(p.endswith("encoder.bilstm.layers") for p in paths), paths
    assert "did you mean 'ais'" in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, aislib.Error)
    with pytest.raises(aislib.ConfigError, match="no pose layout"):
        aislib.build_model({"head": {"name": "ais"}})


def test_parameters_are_the_cpp_tensors():
    model = tiny()
    params = model.parameters()
    assert params and all(type(p) is torch.nn.Parameter for p in params)
    assert sum(p.numel() for p in params) == model.num_parameters()
    # The same Python objects every time, also after they were dropped and collected: torch keeps
    # the PyObject of a live C++ tensor, with its class.
    ids = [id(p) for p in params]
    ptrs = [p.data_ptr() for p in params]
    del params
    gc.collect()
    again = model.parameters()
    assert [p.data_ptr() for p in again] == ptrs
    assert all(type(p) is torch.nn.Parameter for p in again)
    assert [id(p) for p in again] == ids
    # Writing into a Parameter changes the C++ model's forward.
    poses, keymask = batch()
    with torch.no_grad():
        before = model(poses, keymask).p_pred.clone()
        for p in again:
            p.zero_()
        after = model(poses, keymask).p_pred
    assert not torch.allclose(before, after)
    state = model.state_dict()
    assert all(float(t.abs().sum()) == 0 for t in state.values())


def test_gradients_of_a_python_loss_reach_the_cpp_parameters_and_adam_trains():
    model = tiny()
    model.train()
    poses, keymask = batch(b=4, n=16)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    first = None
    for step in range(40):
        opt.zero_grad()
        out = model(poses, keymask)
        loss = (out.p_pred - poses).abs().mean()
        loss.backward()
        if step == 0:
            first = float(loss)
            grads = [p.grad for p in model.parameters()]
            assert all(g is not None for g in grads)
            assert sum(float(g.abs().sum()) for g in grads) > 0
        opt.step()
    assert float(loss) < 0.8 * first, (first, float(loss))


def test_gradient_matches_finite_difference():
    model = tiny()
    model.eval()
    poses, keymask = batch()
    p = model.parameters()[-1]  # the last layer's bias
    out = model(poses, keymask)
    loss = out.p_pred.sum()
    loss.backward()
    g = p.grad[0].item()
    eps = 1e-2
    with torch.no_grad():
        p[0] += eps
        up = model(poses, keymask).p_pred.sum().item()
        p[0] -= 2 * eps
        down = model(poses, keymask).p_pred.sum().item()
        p[0] += eps
    assert g == pytest.approx((up - down) / (2 * eps), rel=2e-2, abs=1e-3)


def test_nn_module_wrapper_registers_the_same_tensors():
    model = tiny()
    net = aislib.nn.Module(model)
    assert isinstance(net, torch.nn.Module)
    mine = [p for p in net.parameters()]
    theirs = model.parameters()
    assert len(mine) == len(theirs) and all(a is b for a, b in zip(mine, theirs))
    assert all("." not in n for n in net.state_dict())
    net.eval()
    assert not model.training
    net.train()
    assert model.training
    loss = aislib.train.PoseLoss(15)
    wrapped = aislib.nn.Module(loss)
    assert list(wrapped.parameters())[0] is loss.sigma


def test_pose_loss_sigma_is_a_parameter_with_grad():
    loss = aislib.train.PoseLoss(15)
    assert type(loss.sigma) is torch.nn.Parameter and loss.sigma.shape == (15,)
    poses, keymask = batch()
    pred = poses + 0.5
    valid = torch.ones(2, 12, dtype=torch.bool)
    value = loss(pred, poses, valid, keymask)
    # sum_d (|0.5| / (2 * 1) + log 2) with sigma = 1.
    assert float(value) == pytest.approx(15 * (0.25 + torch.log(torch.tensor(2.0)).item()), rel=1e-6)
    value.backward()
    assert loss.sigma.grad is not None and loss.sigma.grad.shape == (15,)


# --- bad input ------------------------------------------------------------------------------------

def test_wrong_dtype_raises_type_error_naming_argument_and_shape():
    model = tiny()
    poses, keymask = batch()
    with pytest.raises(TypeError, match=r"argument 'poses': expected a float32 tensor of shape "
                                        r"\[B, N, D=15\], got float64 \[2, 12, 15\]"):
        model(poses.double(), keymask)
    with pytest.raises(TypeError, match=r"argument 'keymask': expected a bool tensor of shape "
                                        r"\[B=2, N=12\]"):
        model(poses, keymask.int())
    with pytest.raises(TypeError):
        model([[0.0]], keymask)


def test_wrong_rank_and_shapes_raise_value_error():
    model = tiny()
    poses, keymask = batch()
    with pytest.raises(ValueError, match=r"argument 'poses': expected shape \[B, N, D=15\], got "
                                         r"\[12, 15\] \(rank 2 instead of 3\)"):
        model(poses[0], keymask)
    with pytest.raises(ValueError, match=r"argument 'keymask': expected shape \[B=2, N=12\], "
                                         r"got \[2, 11\]"):
        model(poses, keymask[:, :11])
    with pytest.raises(ValueError, match=r"argument 'lengths': every length must be in \[1, N\]"):
        model(poses, keymask, torch.tensor([12, 13]))
    with pytest.raises(ValueError, match="argument 'keys'"):
        model(poses, keys=[[0, 99], [0]])


def test_d_mismatch_with_checkpoint_names_the_expected_d(tmp_path):
    model = tiny()
    path = tmp_path / "m.ckpt"
    aislib.save_checkpoint(str(path), model)
    loaded = aislib.load_checkpoint(str(path))
    poses, keymask = batch(d=13)
    with pytest.raises(ValueError, match=r"argument 'poses': expected shape \[B, N, D=15\], got "
                                         r"\[2, 12, 13\] \(D = 13 instead of 15, D of the "
                                         r"model's rig\)"):
        loaded(poses, keymask)


def test_non_cpu_tensor_raises_value_error():
    # This torch is a CPU build (no CUDA tensors can be made here); the meta device stands in for
    # any non-CPU device: the check is on tensor.device, not on CUDA specifically.
    model = tiny()
    poses, keymask = batch()
    meta = torch.empty(2, 12, 15, device="meta")
    with pytest.raises(ValueError, match=r"argument 'poses': the tensor is on meta; this aislib "
                                         r"build runs on the CPU only"):
        model(meta, keymask)
    if torch.cuda.is_available():  # a CUDA build of torch: the real thing
        with pytest.raises(ValueError, match="argument 'poses': the tensor is on cuda"):
            model(poses.cuda(), keymask)


def test_library_errors_map_to_python_exception_classes(tmp_path):
    with pytest.raises(aislib.IoError) as e:
        aislib.io.read_bvh(str(tmp_path / "missing.bvh"))
    assert isinstance(e.value, OSError) and "missing.bvh" in str(e.value)
    with pytest.raises(aislib.CheckpointError, match="cannot open checkpoint"):
        aislib.load_checkpoint(str(tmp_path / "missing.ckpt"))
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(b"AISLIBCK" + b"\0" * 40)
    with pytest.raises(aislib.CheckpointError):
        aislib.load_checkpoint(str(bad))
    with pytest.raises(aislib.ParseError) as e:
        aislib.io.parse_bvh("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n", "x.bvh")
    assert e.value.file == "x.bvh" and e.value.line >= 1
    with pytest.raises(aislib.ConfigError, match="unknown schedule"):
        aislib.schedules.get("dbaa")
    with pytest.raises(ValueError, match="unknown"):
        aislib.eval.baseline("nope")


def test_forward_releases_the_gil():
    """While a thread runs C++ forwards, the main thread keeps running Python: with the GIL held
    through each forward it could wake up only between them."""
    import threading
    import time

    torch.manual_seed(0)
    model = aislib.build_model({"rig": RIG, "encoder": {"bilstm": {"layers": 2, "hidden": 64}}})
    # Each forward must last many of the main thread's 5 ms sleeps: with the GIL held it could
    # wake at most once per forward. Grow the batch until one takes at least 50 ms.
    batch = 16
    while True:
        poses = torch.randn(batch, 256, 15)
        keymask = torch.zeros(batch, 256, dtype=torch.bool)
        keymask[:, ::8] = True
        with torch.no_grad():
            model(poses, keymask)  # warm-up
            start = time.time()
            model(poses, keymask)
            single = time.time() - start
        if single >= 0.05 or batch >= 2048:
            break
        batch *= 2
    reps = 5
    done = threading.Event()

    def work():
        with torch.no_grad():
            for _ in range(reps):
                model(poses, keymask)
        done.set()

    worker = threading.Thread(target=work)
    wakeups = 0
    start = time.time()
    worker.start()
    while not done.is_set():
        time.sleep(0.005)
        wakeups += 1
    worker.join()
    elapsed = time.time() - start
    # Released: about reps * single / 5 ms >= 50 wake-ups; held: at most reps + 1.
    assert wakeups > 3 * reps, (wakeups, reps, single, elapsed)
