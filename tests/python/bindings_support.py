"""Shared helpers of the binding tests: paths, the ais binary, a tiny generated dataset."""
import json
import os
import pathlib
import subprocess

import aislib

REPO = pathlib.Path(__file__).resolve().parents[2]


def data_dir() -> pathlib.Path:
    d = pathlib.Path(os.environ.get("AISLIB_DATA_DIR", REPO.parent / "shared" / "data"))
    assert d.is_dir(), f"the shared data folder is missing: {d} (set AISLIB_DATA_DIR)"
    return d


def ais_binary() -> pathlib.Path:
    """build/apps/ais of this checkout, or $AIS_BINARY."""
    p = pathlib.Path(os.environ.get("AIS_BINARY", REPO / "build" / "apps" / "ais"))
    assert p.is_file(), f"the ais binary is missing: {p} (build target ais, or set AIS_BINARY)"
    return p


def tests_binary() -> pathlib.Path:
    p = pathlib.Path(os.environ.get("AISLIB_TESTS_BINARY",
                                    REPO / "build" / "tests" / "aislib_tests"))
    assert p.is_file(), f"the C++ test binary is missing: {p} (build target aislib_tests)"
    return p


def run_ais(*args, cwd=None, env=None, timeout=300):
    e = dict(os.environ, OPENBLAS_NUM_THREADS="1", AISLIB_LOG="warn")
    e.update(env or {})
    r = subprocess.run([str(ais_binary()), *map(str, args)], cwd=cwd, env=e, capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode == 0, f"ais {' '.join(map(str, args))} failed ({r.returncode}):\n" \
                              f"{r.stdout}\n{r.stderr}"
    return r


def read_json(path):
    with open(path) as f:
        return json.load(f)


def tiny_dataset(folder: pathlib.Path, clips=8, pose_dim=48, seed=3):
    """A small generated dataset on disk (readable by ais eval --data): its SyntheticClips."""
    character = aislib.data.SyntheticCharacter(pose_dim=pose_dim, min_frames=40, max_frames=80,
                                               character_seed=1)
    made = [character.generate_clip(f"synth_{i:05d}", seed * 1000 + i) for i in range(clips)]
    aislib.data.write_synthetic_dataset(str(folder), made, character.options, seed)
    return made


TINY_MODEL = {
    "encoder": {"name": "bilstm", "bilstm": {"layers": 1, "hidden": 16}},
    "head": {"name": "ais", "mlp": {"depth": 2, "width": 32}},
}
