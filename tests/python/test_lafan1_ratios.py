"""scripts/lafan1_ratios.py: each row's L2P over the same table's Interp, and the published ratios."""
import pytest

from script_support import load_script

CSV = """# written by: `ais run experiments/x.yaml`
model,set,metric,mean,std,seeds
recipe,lafan1_gap5,l2p,0.200000,0.010000,3
recipe,lafan1_gap5,l2q,0.100000,0.000000,3
recipe,lafan1_gap15,l2p,0.750000,0.010000,3
recipe,lafan1_gap30,l2p,1.800000,0.010000,3
recipe,lafan1_gap45,l2p,2.700000,0.010000,3
slerp,lafan1_gap5,l2p,0.250000,0.000000,1
slerp,lafan1_gap15,l2p,1.000000,0.000000,1
slerp,lafan1_gap30,l2p,2.000000,0.000000,1
slerp,lafan1_gap45,l2p,3.000000,0.000000,1
"""


def test_ratios_divide_by_the_same_tables_interp(tmp_path):
    lr = load_script("lafan1_ratios")
    path = tmp_path / "r.csv"
    path.write_text(CSV)
    l2p = lr.read_l2p(path)
    assert l2p["recipe"][0] == [0.2, 0.75, 1.8, 2.7] and l2p["recipe"][2] == 3
    text = lr.table(path)
    assert "| recipe (mean of 3 seeds) | ours | 0.80 | 0.75 | 0.90 | 0.90 |" in text
    # Δ-Interpolator's published L2P over the official Interp: 0.129 / 0.373 = 0.35; gap 45 unpublished.
    assert "| Δ-Interpolator (Oreshkin et al. 2022) | full | 0.35 | 0.37 | 0.43 | – |" in text
    assert "slerp (" not in text


def test_a_table_without_interp_is_an_error(tmp_path):
    lr = load_script("lafan1_ratios")
    path = tmp_path / "r.csv"
    path.write_text("\n".join(line for line in CSV.splitlines() if not line.startswith("slerp")))
    with pytest.raises(SystemExit, match="no slerp row"):
        lr.read_l2p(path)
