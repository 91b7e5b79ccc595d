"""torch.nn.Module wrappers around aislib's C++ modules.

``aislib.models.Model.parameters()`` already yields ``torch.nn.Parameter`` objects that ARE the
C++ tensors, so ``torch.optim`` works on a Model directly. ``aislib.nn.Module`` adds the rest of
the ``torch.nn.Module`` protocol (``state_dict``, ``named_parameters``, ``train``/``eval``,
composition with other modules, hooks) for Python training loops.
"""
import torch


class Module(torch.nn.Module):
    """A ``torch.nn.Module`` whose parameters are an aislib model's (or loss's) C++ tensors.

    >>> model = aislib.build_model({"rig": {"rotations": 1}, "encoder": {"bilstm": {"hidden": 8}}})
    >>> net = aislib.nn.Module(model)
    >>> out = net(poses, keymask)            # model.forward: a ModelOutput
    >>> torch.optim.Adam(net.parameters())   # the same tensors as model.parameters()

    Parameter names are the C++ names with "." replaced by "__" (torch.nn forbids dots).
    Keep the module on the CPU in float32: ``.to()``/``.double()`` would change the C++ tensors
    too (they are the same tensors), and the C++ model runs in float32 on the CPU.
    """

    def __init__(self, inner):
        super().__init__()
        if not hasattr(inner, "parameters"):
            raise TypeError("aislib.nn.Module: expected an aislib Model or PoseLoss, got "
                            f"{type(inner).__name__}")
        object.__setattr__(self, "inner", inner)
        named = (inner.named_parameters() if hasattr(inner, "named_parameters")
                 else [(f"p{i}", p) for i, p in enumerate(inner.parameters())])
        for name, param in named:
            self.register_parameter(name.replace(".", "__"), param)
        if hasattr(inner, "train") and hasattr(inner, "training"):
            self.training = inner.training

    def forward(self, *args, **kwargs):
        return self.inner.forward(*args, **kwargs)

    def train(self, mode: bool = True):
        super().train(mode)
        if hasattr(self.inner, "train") and hasattr(self.inner, "training"):
            self.inner.train(mode)
        return self

    def extra_repr(self) -> str:
        return repr(self.inner)


__all__ = ["Module"]
