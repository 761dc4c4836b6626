"""The command line: version, help, and user mistakes turned into one line and exit code 2."""

import pytest

from preshape.cli.main import build_parser, main


def test_version_prints_and_exits_zero(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("preshape ")


def test_unknown_command_exits_two(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [["plan", "cuboid", "--task", "lateral"], ["bench"], ["verify", "p.json", "--object", "x"]],
)
def test_wrist_error_is_one_option_in_metres(argv: list[str]) -> None:
    parser = build_parser()
    assert parser.parse_args(argv).wrist_error == 0.01
    assert parser.parse_args([*argv, "--wrist-error", "0.005"]).wrist_error == 0.005
