"""aislib: neural motion in-betweening of keyframe animation (AIS-BiLSTM).

The compiled core lives in ``aislib._aislib``; this package checks that the torch it was built
against is the torch imported here.
"""
import torch

from . import _aislib

_built = _aislib.__torch_version__
if not torch.__version__.startswith(_built):
    raise ImportError(
        f"aislib was built against torch {_built} but torch {torch.__version__} is imported; "
        "rebuild aislib (scripts/build.sh) with this torch")

__version__ = "0.1.0"
