import json

import pytest

from ihmkit.cli import main


@pytest.fixture
def run(capsys):
    """Run ``ihmkit ARGS`` in-process: ``(exit code, stdout, stderr)``."""

    def _run(args: str | list[str]):
        argv = args.split() if isinstance(args, str) else list(args)
        code = main(argv)
        out = capsys.readouterr()
        return code, out.out, out.err

    return _run


@pytest.fixture
def run_json(run):
    """Run ``ihmkit ARGS --json``: ``(exit code, the one JSON object, stderr)``."""

    def _run(args: str):
        code, out, err = run(f"{args} --json")
        return code, json.loads(out), err

    return _run


@pytest.fixture
def plan_help(capsys) -> str:
    """The text of ``ihmkit plan --help``."""
    with pytest.raises(SystemExit) as info:
        main(["plan", "--help"])
    assert info.value.code == 0
    return capsys.readouterr().out
