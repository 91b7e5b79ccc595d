"""aislib.models.precision from Python: the context manager, the fallback where bf16 is not
native (forced by AISLIB_DISABLE_BF16), and a bf16 forward and backward against fp32."""
import pytest
import torch

import aislib
from bindings_support import TINY_MODEL

RIG = {"rotations": 2, "translations": 1}  # D = 15


def tiny():
    torch.manual_seed(0)
    return aislib.build_model({"rig": RIG, **TINY_MODEL})


def batch(b=3, n=16, d=15):
    g = torch.Generator().manual_seed(4)
    poses = torch.randn(b, n, d, generator=g)
    keymask = torch.zeros(b, n, dtype=torch.bool)
    keymask[:, ::5] = True
    keymask[:, -1] = True
    return poses, keymask


def test_unknown_precision_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown precision 'fp16' \(known: fp32, bf16\)"):
        aislib.models.precision("fp16")
    with pytest.raises(ValueError, match="fp16"):
        aislib.models.resolve_precision("fp16")


def test_bf16_falls_back_to_fp32_where_disabled(monkeypatch):
    monkeypatch.setenv("AISLIB_DISABLE_BF16", "1")
    assert not aislib.models.bf16_supported()
    assert aislib.models.resolve_precision("bf16") == "fp32"
    model = tiny()
    poses, keymask = batch()
    with torch.no_grad():
        want = model(poses, keymask).p_pred
        with aislib.models.precision("bf16") as got_precision:
            assert got_precision == "fp32"
            assert aislib.models.gemm_precision() == "fp32"
            got = model(poses, keymask).p_pred
    assert torch.equal(got, want)  # fp32 exactly


@pytest.mark.skipif(not aislib.models.bf16_supported(), reason="no avx512_bf16 on this CPU")
def test_bf16_forward_and_backward_match_fp32_within_bf16_tolerance():
    model = tiny()
    poses, keymask = batch()
    weight = torch.randn(3, 16, 15, generator=torch.Generator().manual_seed(9))

    def run(precision):
        for p in model.parameters():
            p.grad = None
        with aislib.models.precision(precision) as got_precision:
            assert got_precision == precision
            assert aislib.models.gemm_precision() == precision
            out = model(poses, keymask).p_pred
        (out * weight).sum().backward()  # outside the block: the forward's precision holds
        return out.detach(), torch.cat([p.grad.flatten() for p in model.parameters()
                                        if p.grad is not None])

    assert aislib.models.gemm_precision() == "fp32"
    y32, g32 = run("fp32")
    y16, g16 = run("bf16")
    assert y16.dtype == torch.float32
    rel = lambda a, b: float((a - b).norm() / b.norm())  # noqa: E731
    assert 1e-5 < rel(y16, y32) < 1e-2  # bf16's rounding shows, and stays small
    assert rel(g16, g32) < 3e-2
    y16b, g16b = run("bf16")
    assert torch.equal(y16b, y16) and torch.equal(g16b, g16)  # deterministic
