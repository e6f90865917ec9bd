"""``ihmkit experiment smc``: the paper's three tools, JSON and plots."""

import json
import math

import pytest

from ihmkit.cli import main

FIELDS = {
    "tool", "inertia_kg_m2", "mass_kg", "final_error_deg", "rms_error_deg", "max_error_deg",
    "d_min_m", "d_max_m", "saturated_fraction", "dropped", "reached", "reason",
}  # fmt: skip


def test_smc_study_writes_the_documented_json_and_figures(tmp_path, capsys):
    out = tmp_path / "smc.json"
    rc = main(["experiment", "smc", "--seed", "3", "--json", str(out), "--plot", str(tmp_path)])
    text = capsys.readouterr().out
    assert rc == 0, text
    runs = json.loads(out.read_text())["runs"]
    assert [r["tool"] for r in runs] == ["tool1", "tool2", "tool3"]
    for run in runs:
        assert FIELDS <= set(run)
        assert run["d_max_m"] - run["d_min_m"] == pytest.approx(0.0055)
        assert run["reason"] in ("completed", "dropped")
        assert math.isfinite(run["final_error_deg"])
        assert run["reached"] == (not run["dropped"] and run["final_error_deg"] <= 1.0)
        assert (tmp_path / f"smc_{run['tool']}.png").stat().st_size > 10_000
    assert runs[2]["mass_kg"] == pytest.approx(84.17e-3)
    assert "tool3" in text and "paper" in text


def test_smc_study_rejects_bad_options(capsys):
    assert main(["experiment", "smc", "--window-mm", "-1"]) == 1
    assert "window_mm must be > 0" in capsys.readouterr().err
    assert main(["experiment", "smc", "--mass-scale", "0"]) == 1
    assert "mass_scale" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["experiment", "smc", "--friction", "lugre"])


def test_smc_study_repeats_each_tool_over_task_seeds(tmp_path, capsys):
    from ihmkit.experiments import pivot_tasks, task_seeds

    tasks = pivot_tasks(seed=5, seeds=3)
    assert [t["tool"] for t in tasks] == ["tool1", "tool2", "tool3"] * 3
    assert [t["seed"] for t in tasks] == task_seeds(5, 9)
    assert [t["seed"] for t in pivot_tasks(seed=5)] == task_seeds(5, 3)  # one study
    out = tmp_path / "smc.json"
    rc = main(["experiment", "smc", "--seeds", "2", "--jobs", "2", "--json", str(out),
               "--controller", "pi"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0, text
    doc = json.loads(out.read_text())
    assert len(doc["runs"]) == 6 and len({r["seed"] for r in doc["runs"]}) == 6
    for tool in ("tool1", "tool2", "tool3"):
        finals = [r["final_error_deg"] for r in doc["runs"] if r["tool"] == tool]
        mean, std = doc["summary"][tool]["final_error_deg"]
        assert mean == pytest.approx(sum(finals) / 2)
        assert std == pytest.approx(abs(finals[0] - finals[1]) / 2)
        reached = [r["reached"] for r in doc["runs"] if r["tool"] == tool]
        assert doc["summary"][tool]["reached"][0] == pytest.approx(sum(reached) / 2)
    assert "mean+-std" in text and "reached" in text
    assert main(["experiment", "smc", "--seeds", "0"]) == 1
    assert "seeds" in capsys.readouterr().err
