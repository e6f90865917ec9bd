"""open_devices: named steps in order, undone when one fails, recorded in the run log."""

import pytest

from ihmkit.errors import ConfigurationError, DisconnectedError, IhmkitError, SetupError
from ihmkit.hw.bundle import SetupStep, open_devices
from ihmkit.hw.safety import RunLog, read_run_log


class Device:
    """Something a step opens: records its close in ``events``."""

    def __init__(self, name, events, fail_close=None):
        self.name, self.events, self.fail_close = name, events, fail_close

    def close(self):
        self.events.append(f"close {self.name}")
        if self.fail_close is not None:
            raise self.fail_close


def opener(name, events, **kwargs):
    def run(got):
        events.append(f"open {name} after {sorted(got)}")
        return Device(name, events, **kwargs)

    return run


def failing(err, events):
    def run(got):
        events.append("the failing step runs")
        raise err

    return run


def test_steps_run_in_order_and_see_the_earlier_results(tmp_path):
    events = []
    steps = [
        SetupStep("calibration", "calibration file hand.json", lambda got: {"offset": 0.1}),
        SetupStep("bus", "servo bus on /dev/a", opener("bus", events)),
        SetupStep(None, "servo limits", lambda got: events.append(got["calibration"]["offset"])),
        SetupStep(("pose_source", "model"), "camera 0", lambda got: ("source", "pinhole")),
    ]
    with RunLog(tmp_path / "run.jsonl") as log:
        opened = open_devices(steps, log=log)
    assert list(opened) == ["calibration", "bus", "pose_source", "model"]
    assert opened["pose_source"] == "source" and opened["model"] == "pinhole"
    assert events == ["open bus after ['calibration']", 0.1]  # nothing closed
    setup = [r for r in read_run_log(tmp_path / "run.jsonl") if r["event"] == "setup"]
    assert setup[0]["steps"] == [s.name for s in steps]


def test_a_failing_step_closes_what_was_opened_last_first_and_is_logged(tmp_path):
    events = []
    err = DisconnectedError("/dev/ttyUSB9 does not exist")
    steps = [
        SetupStep("bus", "servo bus on /dev/a", opener("bus", events)),
        SetupStep("calibration", "a loaded file", lambda got: {"not": "a device"}),
        SetupStep("friction_board", "friction board on /dev/b", opener("board", events)),
        SetupStep("pose_source", "camera '/dev/ttyUSB9'", failing(err, events)),
        SetupStep("never", "never run", opener("never", events)),
    ]
    path = tmp_path / "run.jsonl"
    with pytest.raises(SetupError) as info, RunLog(path) as log:
        open_devices(steps, log=log)
    assert events == [
        "open bus after []",
        "open board after ['bus', 'calibration']",
        "the failing step runs",
        "close board",
        "close bus",
    ]
    failure = info.value
    assert failure.step == "camera '/dev/ttyUSB9'"
    assert failure.cause is err and failure.__cause__ is err
    assert failure.completed == ("servo bus on /dev/a", "a loaded file", "friction board on /dev/b")
    assert str(failure) == (
        "camera '/dev/ttyUSB9' failed: DisconnectedError: /dev/ttyUSB9 does not exist"
    )
    assert isinstance(failure, IhmkitError) and isinstance(failure, RuntimeError)
    records = read_run_log(path, strict=True)
    (failed,) = [r for r in records if r["event"] == "setup_failed"]
    assert failed["step"] == "camera '/dev/ttyUSB9'"
    assert failed["completed"] == list(failure.completed)
    assert failed["error"] == {"type": "DisconnectedError", "message": str(err)}
    assert "close_errors" not in failed
    assert not [r for r in records if r["event"] == "setup"]
    assert records[-1]["event"] == "end" and records[-1]["error_type"] == "SetupError"


def test_the_message_is_one_line_whatever_the_cause_says():
    steps = [SetupStep("x", "the step", failing(ValueError("two\n  lines\tand tabs"), []))]
    with pytest.raises(SetupError, match=r"^the step failed: ValueError: two lines and tabs$"):
        open_devices(steps)


def test_a_device_that_fails_to_close_is_reported_and_the_rest_still_closed(tmp_path):
    events = []
    steps = [
        SetupStep("a", "device a", opener("a", events)),
        SetupStep("b", "device b", opener("b", events, fail_close=OSError("b is stuck"))),
        SetupStep("c", "device c", failing(KeyError("c"), events)),
    ]
    path = tmp_path / "run.jsonl"
    with pytest.raises(SetupError, match="device c failed: KeyError") as info:
        with RunLog(path) as log:
            open_devices(steps, log=log)
    assert events[-2:] == ["close b", "close a"]
    assert any("b is stuck" in note for note in info.value.__notes__)
    (failed,) = [r for r in read_run_log(path) if r["event"] == "setup_failed"]
    assert failed["close_errors"] == ["Device: OSError: b is stuck"]


def test_an_interrupt_closes_and_is_logged_then_propagates_unwrapped(tmp_path):
    events = []
    steps = [
        SetupStep("a", "device a", opener("a", events)),
        SetupStep(None, "waiting", failing(KeyboardInterrupt(), events)),
    ]
    path = tmp_path / "run.jsonl"
    with pytest.raises(KeyboardInterrupt), RunLog(path) as log:
        open_devices(steps, log=log)
    assert events[-1] == "close a"
    records = read_run_log(path)
    (failed,) = [r for r in records if r["event"] == "setup_failed"]
    assert failed["step"] == "waiting" and failed["error"]["type"] == "KeyboardInterrupt"
    assert records[-1]["outcome"] == "interrupted"


def test_a_tuple_key_needs_as_many_values_and_its_devices_are_closed_otherwise():
    events = []

    def two_devices_and_a_spare(got):
        return (Device("x", events), Device("y", events), Device("z", events))

    steps = [SetupStep(("x", "y"), "two things", two_devices_and_a_spare)]
    with pytest.raises(SetupError, match="must return 2 values") as info:
        open_devices(steps)
    assert isinstance(info.value.cause, ConfigurationError)
    assert events == ["close z", "close y", "close x"]


def test_a_result_kept_under_no_key_is_not_owned():
    events = []
    steps = [
        SetupStep(None, "a check", opener("check", events)),
        SetupStep("b", "fails", failing(ValueError("no"), events)),
    ]
    with pytest.raises(SetupError):
        open_devices(steps)
    assert "close check" not in events


def test_keys_used_twice_are_refused_before_anything_runs():
    events = []
    steps = [
        SetupStep("bus", "servo bus on /dev/a", opener("a", events)),
        SetupStep(("pose_source", "bus"), "camera", opener("b", events)),
    ]
    with pytest.raises(ConfigurationError, match="'bus' is used twice"):
        open_devices(steps)
    assert events == []
    with pytest.raises(ConfigurationError, match="SetupStep objects"):
        open_devices([("bus", "servo bus", lambda got: None)])


@pytest.mark.parametrize(
    "key, name, run, match",
    [
        ("", "named", lambda got: None, "non-empty str"),
        (("a", 3), "named", lambda got: None, "non-empty str"),
        ("a", "  ", lambda got: None, "name must be"),
        ("a", "named", None, "run must be callable"),
    ],
    ids=["empty-key", "tuple-with-int", "blank-name", "no-run"],
)
def test_a_malformed_step_is_refused(key, name, run, match):
    with pytest.raises(ConfigurationError, match=match):
        SetupStep(key, name, run)


def test_a_log_closed_already_is_not_written(tmp_path):
    path = tmp_path / "run.jsonl"
    log = RunLog(path)
    log.close()
    assert open_devices([SetupStep("a", "a", lambda got: 1)], log=log) == {"a": 1}
    with pytest.raises(SetupError):
        open_devices([SetupStep("a", "a", failing(ValueError("x"), []))], log=log)
    assert read_run_log(path) == []
