"""examples/quickstart.ipynb runs headless (nbclient); any failing cell fails the test."""
import os
import pathlib
import time

import nbformat
from nbclient import NotebookClient

import aislib
from bindings_support import REPO, data_dir


def test_quickstart_notebook_runs_headless(tmp_path, monkeypatch):
    path = REPO / "examples" / "quickstart.ipynb"
    nb = nbformat.read(str(path), as_version=4)
    assert nb.nbformat == 4
    # The kernel inherits this environment: a short training run, outputs in tmp_path.
    monkeypatch.setenv("AISLIB_QUICKSTART_SECONDS", "15")
    monkeypatch.setenv("AISLIB_QUICKSTART_OUT", str(tmp_path))
    monkeypatch.setenv("AISLIB_DATA_DIR", str(data_dir()))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    # The kernel runs in examples/: make PYTHONPATH absolute (PYTHONPATH=build/python is relative
    # to the repository) and put this aislib first.
    paths = [str(pathlib.Path(aislib.__file__).resolve().parents[1])]
    paths += [str(pathlib.Path(p).resolve()) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
              if p]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(paths))
    start = time.time()
    client = NotebookClient(nb, timeout=170, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError naming the failing cell
    elapsed = time.time() - start
    assert elapsed < 180, f"the notebook took {elapsed:.0f} s (limit 180 s)"
    figure = tmp_path / "quickstart_curve.png"
    assert figure.is_file() and figure.stat().st_size > 10_000
    assert (tmp_path / "quickstart.ckpt").is_file()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.get("outputs", []))
    for row in ("AIS-BiLSTM (15 s)", "SLERP", "spline"):
        assert row in text
