"""Every figure the documentation quotes from results/ is the file as its runner wrote it."""
import importlib.util
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "sync_docs.py"


def load_sync():
    spec = importlib.util.spec_from_file_location("sync_docs", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def quoted_files():
    sync = load_sync()
    pages = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
    return [(page, path) for page in pages for path, _, _ in sync.blocks(page.read_text())]


def test_quoted_results_files_exist_and_carry_their_provenance():
    quoted = quoted_files()
    assert quoted, "docs/ quotes no results file"
    for page, path in quoted:
        text = (ROOT / path).read_text()
        assert path.startswith("results/"), f"{page}: quotes {path}, outside results/"
        assert re.search(r"^- written by: `(ais |scripts/|bench/)", text, re.M), f"{path}: no command"
        revision = re.search(r"^- revision: ([0-9a-f]{7,}\S*)$", text, re.M)
        assert revision, f"{path}: no revision"
        assert not revision.group(1).endswith("-dirty"), f"{path}: written from a dirty tree"
        assert re.search(r"^- machine: ", text, re.M), f"{path}: no machine"
        # A table collected from earlier runs names where they were trained: never a dirty tree.
        runs = re.search(r"^- runs: (.*)$", text, re.M)
        assert not (runs and "-dirty" in runs.group(1)), f"{path}: runs trained from a dirty tree"


def test_docs_quote_results_files_verbatim():
    run = subprocess.run([sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True)
    assert run.returncode == 0, "stale quotes; run scripts/sync_docs.py:\n" + run.stdout + run.stderr


def test_sync_rewrites_a_stale_block(tmp_path):
    sync = load_sync()
    results = tmp_path / "results"
    results.mkdir()
    (results / "x.md").write_text("| a | 1 |\n")
    page = tmp_path / "page.md"
    page.write_text("intro\n<!-- include results/x.md -->\n| a | 0 |\n<!-- end include -->\nafter\n")
    sync.ROOT = tmp_path
    assert sync.sync(page, check=True) == ["results/x.md"]
    assert "| a | 0 |" in page.read_text()
    assert sync.sync(page, check=False) == ["results/x.md"]
    assert page.read_text() == "intro\n<!-- include results/x.md -->\n| a | 1 |\n<!-- end include -->\nafter\n"
    assert sync.sync(page, check=True) == []
