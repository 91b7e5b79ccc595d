"""scripts/val_curves.py: the convergence table is computed from the trainer's metrics.jsonl."""
import json
import sys

import pytest

from script_support import load_script


def write_run(root, variant, seed, vals, revision="abc1234", key="val_stl1"):
    run = root / variant / f"seed{seed}"
    run.mkdir(parents=True)
    lines = []
    for i, v in enumerate(vals, start=1):
        lines.append(json.dumps({"loss": 1.0, "step": 100 * i}))  # training lines carry no val_stl1
        lines.append(json.dumps({"best_" + key: v, "step": 100 * i, key: v}))
    (run / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    (run / "provenance.json").write_text(json.dumps({"git_revision": revision}))


def test_summary_follows_the_definition(tmp_path):
    vc = load_script("val_curves")
    # Steps 100..400: 50 % of 400 is step 200, 75 % is step 300.
    write_run(tmp_path, "a", 0, [4.0, 3.0, 2.0, 1.5])
    write_run(tmp_path, "a", 1, [4.0, 5.0, 2.0, 2.5])
    runs = vc.read_runs(tmp_path)
    assert runs["a"]["seed0"] == [(100, 4.0), (200, 3.0), (300, 2.0), (400, 1.5)]
    (variant, seeds, steps, half, three_q, final, best, best_step, gain), = vc.summary_rows(runs)
    assert (variant, seeds, steps) == ("a", 2, 400)
    assert half == pytest.approx(4.0) and three_q == pytest.approx(2.0)
    assert final == pytest.approx(2.0) and best == pytest.approx(1.75)
    assert best_step == pytest.approx(350)  # seed0 at 400, seed1 at 300
    assert gain == pytest.approx((2.0 - 1.75) / 2.0)
    assert vc.trained_at(tmp_path) == ["abc1234"]


def test_markdown_and_png(tmp_path, monkeypatch):
    vc = load_script("val_curves")
    write_run(tmp_path / "runs", "ais", 0, [2.0, 1.8, 1.6, 1.0])
    md, png = tmp_path / "out.md", tmp_path / "out.png"
    monkeypatch.setattr(sys, "argv", ["val_curves.py", str(tmp_path / "runs"), "--markdown", str(md),
                                      "--png", str(png)])
    vc.main()
    text = md.read_text()
    assert text.startswith("- written by: `scripts/val_curves.py ")
    assert "| ais | stl1 | 1 | 400 | 1.800 | 1.600 | 1.000 | 1.000 | 400 | 37.5 % |" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_runs_is_an_error(tmp_path):
    vc = load_script("val_curves")
    with pytest.raises(SystemExit, match="no run with validation scores"):
        vc.read_runs(tmp_path)


def test_each_variant_keeps_its_own_validation_score(tmp_path, monkeypatch):
    vc = load_script("val_curves")
    write_run(tmp_path / "runs", "faithful", 0, [2.0, 1.0])
    write_run(tmp_path / "runs", "recipe", 0, [0.9, 0.8], key="val_lafan1_l2p")
    keys = {}
    runs = vc.read_runs(tmp_path / "runs", keys)
    assert keys == {"faithful": "val_stl1", "recipe": "val_lafan1_l2p"}
    assert runs["recipe"]["seed0"] == [(100, 0.9), (200, 0.8)]
    md, png = tmp_path / "out.md", tmp_path / "out.png"
    monkeypatch.setattr(sys, "argv", ["val_curves.py", str(tmp_path / "runs"), "--markdown", str(md),
                                      "--png", str(png)])
    vc.main()
    text = md.read_text()
    assert "| recipe | lafan1_l2p | 1 | 200 |" in text and "| faithful | stl1 | 1 | 200 |" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
