"""The two documented ways to use the built module outside PYTHONPATH (docs/python.md): a venv
with Debian's torch (--system-site-packages) and either a .pth file pointing at build/python or a
pip install of build/python. Also: the committed .pyi stubs match the built module."""
import ast
import os
import pathlib
import subprocess
import sys

import aislib
from bindings_support import REPO

BUILT = REPO / "build" / "python"
SMOKE = ("import aislib, torch; m = aislib.build_model({'rig': {'rotations': 1}, "
         "'encoder': {'bilstm': {'layers': 1, 'hidden': 8}}, 'head': {'mlp': {'width': 8}}}); "
         "k = torch.zeros(1, 5, dtype=torch.bool); "
         "print(aislib.__file__, tuple(m(torch.zeros(1, 5, 6), k).p_pred.shape))")


def clean_env():
    env = dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INDEX="1")
    env.pop("PYTHONPATH", None)
    return env


def make_venv(path: pathlib.Path, with_pip: bool) -> pathlib.Path:
    args = [sys.executable, "-m", "venv", "--system-site-packages", str(path)]
    if not with_pip:
        args.insert(4, "--without-pip")
    subprocess.run(args, check=True, env=clean_env(), timeout=120)
    return path / "bin" / "python"


def smoke(python: pathlib.Path) -> str:
    r = subprocess.run([str(python), "-c", SMOKE], capture_output=True, text=True, env=clean_env(),
                       cwd="/", timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_venv_with_a_pth_file(tmp_path):
    python = make_venv(tmp_path / "venv", with_pip=False)
    site = subprocess.check_output(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        text=True, env=clean_env()).strip()
    pathlib.Path(site, "aislib.pth").write_text(str(BUILT) + "\n")
    out = smoke(python)
    assert str(BUILT) in out and "(1, 5, 6)" in out


def test_pip_install_of_build_python(tmp_path):
    assert (BUILT / "pyproject.toml").is_file()
    python = make_venv(tmp_path / "venv", with_pip=True)
    r = subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-build-isolation",
                        str(BUILT)], capture_output=True, text=True, env=clean_env(), timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    out = smoke(python)
    assert str(tmp_path / "venv") in out and "(1, 5, 6)" in out


def test_stubs_are_up_to_date_and_parse():
    sys.path.insert(0, str(REPO / "bindings"))
    try:
        import gen_stubs
    finally:
        sys.path.pop(0)
    stubs = gen_stubs.stubs()
    for name, text in stubs.items():
        committed = REPO / "python" / "aislib" / name
        assert committed.is_file(), f"{committed} is missing: run bindings/gen_stubs.py"
        assert committed.read_text() == text, \
            f"{committed} is out of date: PYTHONPATH=build/python /usr/bin/python3 " \
            "bindings/gen_stubs.py python/aislib"
        ast.parse(text, filename=name)
    # Every public name of every area has a stub.
    for area in aislib._AREAS:
        tree = ast.parse(stubs[f"{area}.pyi"])
        names = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
        names |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}  # constants
        public = {n for n in dir(getattr(aislib, area)) if not n.startswith("_")}
        assert public <= names, (area, sorted(public - names))
    assert "torch.Tensor" in stubs["models.pyi"] and "at::Tensor" not in stubs["models.pyi"]
