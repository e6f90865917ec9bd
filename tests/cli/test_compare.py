"""``ihmkit plan --compare`` and ``--heuristic``: Fig. 3 of the VF paper, reproducible."""

import re

import pytest


def _rows(out: str) -> dict:
    rows = {}
    for line in out.splitlines():
        m = re.match(
            r"^(turns|manhattan)\s+(plain A\*|parent-action|weighted|both)\s+([\d.]+)\s+([\d.]+)"
            r"\s+(\d+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)",
            line,
        )
        if m:
            rows[m.group(1), m.group(2)] = {
                "expansions": int(m.group(5)),
                "switches": int(m.group(6)),
                "cost_mm": float(m.group(8)),
            }
    return rows


def test_compare_prints_both_heuristics_and_what_they_show(run, tmp_path):
    png = tmp_path / "fig3.png"
    code, out, _ = run(["plan", "--compare", "--plot", str(png)])
    assert code == 0
    rows = _rows(out)
    assert len(rows) == 8
    # the paper's heuristic: weighting saves expansions (Fig. 3-c), the discount
    # removes switches (Fig. 3-b), as on this query in the paper
    man = {k[1]: v for k, v in rows.items() if k[0] == "manhattan"}
    assert man["weighted"]["expansions"] < 0.9 * man["plain A*"]["expansions"]
    assert man["parent-action"]["switches"] < man["plain A*"]["switches"]
    assert man["both"]["switches"] < man["weighted"]["switches"]
    # ihmkit's heuristic: nothing left for epsilon to save, and the output says so
    turns = {k[1]: v for k, v in rows.items() if k[0] == "turns"}
    assert turns["weighted"]["expansions"] >= 0.9 * turns["plain A*"]["expansions"]
    assert turns["plain A*"]["expansions"] < man["plain A*"]["expansions"] / 10
    flat = " ".join(out.split())
    assert re.search(r"turns: h\(start\) 152\.0 mm is 100% of the optimal cost 152\.0 mm", flat)
    assert "leaves epsilon nothing to save" in flat.split("manhattan:")[0]
    assert re.search(r"manhattan: h\(start\) 72\.0 mm is 47% of the optimal cost", flat)
    # plain A* is optimal with either admissible heuristic
    assert turns["plain A*"]["cost_mm"] == man["plain A*"]["cost_mm"] == 152.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_manhattan_h_start_is_the_finger_space_distance(run):
    """72 mm = |107 - 75| + |115 - 75|: the paper's h, computed here by hand."""
    code, out, _ = run("plan --compare --heuristic manhattan")
    assert code == 0
    assert set(k[0] for k in _rows(out)) == {"manhattan"}
    assert f"h(start) {abs(107 - 75) + abs(115 - 75):.1f} mm" in out


def test_compare_json_is_one_object(run_json):
    code, d, _ = run_json("plan --compare")
    assert code == 0 and d["found"] is True and d["error"] is None
    assert [(s["heuristic"], s["search"]) for s in d["searches"]][:2] == [
        ("turns", "plain A*"),
        ("turns", "parent-action"),
    ]
    assert len(d["searches"]) == 8 and len(d["notes"]) == 2


def test_heuristic_option_picks_the_papers_heuristic(run_json):
    _, turns, _ = run_json("plan --epsilon 1 --beta 1")
    _, man, _ = run_json("plan --epsilon 1 --beta 1 --heuristic manhattan")
    assert man["heuristic"] == "manhattan" and turns["heuristic"] == "turns"
    assert man["cost_m"] == pytest.approx(turns["cost_m"])  # both optimal
    assert man["expansions"] > 10 * turns["expansions"]
