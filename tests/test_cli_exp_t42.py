import json

from ihmkit.cli import main

FIELDS = (
    "object", "case", "adaptive", "reached_all", "time_s", "travel_px", "mean_error_px",
    "max_error_x_px", "max_error_y_px", "reason",
)  # fmt: skip


def test_experiment_t42_prisms_track_only_the_centre_circle(tmp_path, capsys):
    out = tmp_path / "runs.json"
    plots = tmp_path / "plots"
    rc = main(
        [
            "experiment",
            "t42",
            "--objects",
            "prism-2x4cm",
            "--cases",
            "tracking",
            "--seed",
            "1",
            "--json",
            str(out),
            "--plot",
            str(plots),
        ]  # fmt: skip
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "Table I" in text and "4.4/9/19" in text  # the paper's figures beside ours
    runs = json.loads(out.read_text())["runs"]
    assert [r["case"] for r in runs] == [
        "track-circle-left", "track-circle-centre", "track-circle-right",
    ]  # fmt: skip
    for r in runs:
        assert set(FIELDS) <= set(r)
        assert r["object"] == "prism-2x4cm" and r["adaptive"] is False
    left, centre, right = runs
    assert left["reason"] == right["reason"] == "grasp_lost"  # Fig. 9 at the side circles
    # the prism flips (Fig. 9) or, the releasing finger resting on its stop, slips first
    assert "flipped" in left["message"] or "friction cone" in left["message"]
    assert centre["reason"] == "tracked" and centre["reached_all"]
    assert 0.0 < centre["mean_error_px"] < 10.0
    assert len(list(plots.glob("*.png"))) == 3


def test_experiment_t42_rejects_unknown_names(capsys):
    assert main(["experiment", "t42", "--objects", "sphere-1cm"]) == 1
    assert "unknown T42 object" in capsys.readouterr().err
    assert main(["experiment", "t42", "--cases", "juggling"]) == 1
    assert "unknown cases" in capsys.readouterr().err


def test_adaptation_table_pairs_the_trials(capsys):
    from ihmkit._cli_exp_t42 import _print_tables

    def run(adaptive, trial, time_s, travel, heading=(None, 20.0)):
        sps = [{"index": k + 1, "reached": True, "time_s": time_s / 2, "heading_deg": h}
               for k, h in enumerate(heading)]  # fmt: skip
        return {"object": "cylinder-3cm", "case": "adaptive", "adaptive": adaptive,
                "trial": trial, "time_s": time_s, "travel_px": travel, "reached_all": True,
                "reason": "reached_all", "set_points": sps}  # fmt: skip

    runs = [run(False, 1, 60.0, 520.0), run(False, 2, 58.0, 521.0, (None, 30.0)),
            run(True, 1, 59.0, 515.0, (None, 4.0)),
            run(True, 2, 58.5, 514.0, (None, None))]  # fmt: skip
    _print_tables(runs)
    out = capsys.readouterr().out
    # per set point: mean times, and headings over the runs that have one
    assert "Eq. (16)  per set point: time s 29.5 29.5" in out
    assert "heading deg - 25" in out and "heading deg - 4" in out
    assert "59.0 +- 1.0" in out and "58.8 +- 0.2" in out  # means and population stds
    assert "faster in 1/2, shorter in 2/2" in out
    assert "63.8 / 540.2" in out and "81.4 / 672.3" in out
