"""``ihmkit experiment vf`` and ``ihmkit demo``."""

import json
import subprocess
import sys

import pytest

from ihmkit.cli import main


def test_experiment_vf_json_schema(capsys):
    rc = main(
        "experiment vf --objects square:0.025 --methods servo,hybrid --goals goal-1 "
        "--timeout 60 --json -".split()
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["runs"]) == 2
    for run in out["runs"]:
        for key in ("object", "goal", "method", "reached", "reason", "error_m", "switches",
                    "path_length_m", "time_s"):  # fmt: skip
            assert key in run
        assert run["reason"] == "reached"
    assert set(out["summary"]) == {"servo", "hybrid"}
    mean, std = out["summary"]["servo"]["error_m"]
    assert 0.0 <= mean <= 0.003 and std == 0.0


def test_experiment_vf_prints_tables_and_writes_json(tmp_path, capsys):
    path = tmp_path / "vf.json"
    rc = main(
        f"experiment vf --objects square:0.025 --methods planner --goals goal-1 "
        f"--model-error 0.2 --json {path}".split()
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "Motion Planner" in text and "correct object size" in text
    assert "+20 % in the model" in text
    data = json.loads(path.read_text())
    assert sorted(r["model_error"] for r in data["runs"]) == [0.0, 0.2]
    assert "summary_correct_model" in data


def test_experiment_vf_names_the_hands(tmp_path, capsys):
    args = "experiment vf --objects square:0.025 --methods planner --goals goal-1 --json"
    assert main(f"{args} {tmp_path / 'a.json'}".split()) == 0
    text = capsys.readouterr().out
    assert "true hand: the servoing prototype (w_p 6.2 cm, f_w 1.8 cm)" in text
    assert "the planner is told the planner prototype (w_p 5 cm, f_w 1 cm)" in text
    data = json.loads((tmp_path / "a.json").read_text())
    assert (data["hand"], data["planner_hand"]) == ("servoing", "planner")
    assert main(f"{args} {tmp_path / 'b.json'} --hand planner --planner-hand same".split()) == 0
    assert "the planner is told the true hand" in capsys.readouterr().out
    (run,) = json.loads((tmp_path / "b.json").read_text())["runs"]
    assert (run["hand"], run["planner_hand"]) == ("planner", "planner")
    with pytest.raises(SystemExit):
        main(f"{args} - --hand t42".split())


def test_experiment_vf_reseats_before_turns_only_when_asked(capsys):
    """Off by default (the plant turns the object about its two contacts); --reseat
    passes through {high, low} before a turn entered from a slide on the left finger."""
    reseats = {}
    for flag in ("", " --reseat"):
        rc = main(
            f"experiment vf --objects square:0.025 --methods planner --goals goal-2{flag} "
            "--json -".split()
        )
        assert rc == 0
        (run,) = json.loads(capsys.readouterr().out)["runs"]
        reseats[flag] = (run["reseats"], run["switches"], run["plan_switches"])
    assert reseats[""][0] == 0 and reseats[""][1] == reseats[""][2]
    n, switches, planned = reseats[" --reseat"]
    assert n >= 1 and switches == planned + n


def test_experiment_vf_rejects_bad_options(capsys):
    assert main("experiment vf --methods teleop".split()) == 1
    assert "--methods" in capsys.readouterr().err
    assert main("experiment vf --objects circle:1".split()) == 1


def test_demo_prints_both_methods_and_plots(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    plot = tmp_path / "demo.png"
    rc = main(["demo", "--plot", str(plot)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "hybrid (closed loop)" in out and "planner (open loop)" in out
    for row in ("final error", "friction switches", "path length", "time", "replans"):
        assert row in out
    assert plot.exists() and plot.stat().st_size > 1000 and str(plot) in out


def test_demo_runs_with_numpy_alone(tmp_path):
    """What ``pip install .`` gives (numpy, scipy): the demo runs, the plot is skipped."""
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in BLOCKED:\n"
        "            raise ImportError(f'{name} is not installed here')\n"
        "BLOCKED = {'matplotlib', 'cv2', 'serial', 'dynamixel_sdk', 'control', 'filterpy',\n"
        "           'tqdm', 'dask', 'distributed'}\n"
        "sys.meta_path.insert(0, Block())\n"
        "from ihmkit.cli import main\n"
        "sys.exit(main(['demo', '--plot', 'demo.png']))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "plot skipped: matplotlib is not installed" in out.stdout
    assert "hybrid (closed loop)" in out.stdout
    assert not (tmp_path / "demo.png").exists()
