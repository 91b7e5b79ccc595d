"""aislib: neural motion in-betweening of keyframe animation (AIS-BiLSTM).

The compiled core lives in ``aislib._aislib`` (pybind11, linked against libtorch and torch_python:
torch tensors pass in and out without copies). Areas are submodules, as in the C++ library::

    aislib.geometry   rotations, forward kinematics
    aislib.io         BVH and Blender F-curve files
    aislib.rig        schema, pose vectors, clips, normalisation, masking (S0, p_prev, p_next)
    aislib.data       clip loading, windows, splits, the synthetic generator
    aislib.schedules  keypose schedules by name: aislib.schedules.get("dba", level=2)
    aislib.models     build_model, Model.forward (p_pred, alpha, beta, ...), checkpoints
    aislib.eval       STL1, NPSS, L2P, L2Q, baselines, the evaluator, LaFAN1
    aislib.train      run configs, batches, the loss, the trainer, the experiment runner
    aislib.infer      in-betweening with a trained checkpoint (the add-ons' API)
    aislib.zoo        trained models by name: aislib.zoo.list(), aislib.zoo.load("quaternius_male")
    aislib.nn         aislib.nn.Module: a torch.nn.Module around a Model

See docs/python.md.
"""
import sys as _sys

import torch

from . import _aislib

_built = _aislib.__torch_version__
if not torch.__version__.startswith(_built):
    raise ImportError(
        f"aislib was built against torch {_built} but torch {torch.__version__} is imported; "
        "rebuild aislib (scripts/build.sh) with this torch")

__version__ = "0.1.0"

from ._aislib import (CheckpointError, ConfigError, DataError, Error, IoError,  # noqa: E402
                      ParseError, UsageError, log_level, set_log_level)

# The compiled submodules, importable as aislib.<area> (import aislib.schedules works too).
_AREAS = ("geometry", "io", "rig", "data", "schedules", "models", "eval", "train", "infer", "zoo")
for _name in _AREAS:
    _module = getattr(_aislib, _name)
    _module.__name__ = f"aislib.{_name}"
    _sys.modules[f"aislib.{_name}"] = _module
    globals()[_name] = _module
del _name, _module

from . import nn  # noqa: E402

build_model = models.build_model  # noqa: F821 (set above)
load_checkpoint = models.load_checkpoint  # noqa: F821
save_checkpoint = models.save_checkpoint  # noqa: F821
Model = models.Model  # noqa: F821
run_experiment = train.run_experiment  # noqa: F821

__all__ = ["Error", "UsageError", "ParseError", "ConfigError", "DataError", "CheckpointError",
           "IoError", "set_log_level", "log_level", "build_model", "load_checkpoint",
           "save_checkpoint", "Model", "run_experiment", "nn", *_AREAS]
