"""The Python module imports against the torch it was built with."""
import torch

import aislib


def test_version_matches_torch():
    built = aislib._aislib.__torch_version__
    assert torch.__version__.startswith(built), (built, torch.__version__)
    assert aislib.__version__ == "0.1.0"
