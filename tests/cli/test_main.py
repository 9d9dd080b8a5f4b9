"""The ``tirdtrack`` entry point: help everywhere, exit codes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tirdtrack.cli.main import COMMANDS, EXIT_BAD_INPUT, build_parser, main


def test_top_level_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name, _, _ in COMMANDS:
        assert name in out


@pytest.mark.parametrize("name", [c[0] for c in COMMANDS])
def test_every_command_has_help(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert "usage: tirdtrack " + name in capsys.readouterr().out


def test_no_command_is_bad_usage(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == EXIT_BAD_INPUT


def test_console_script_runs() -> None:
    # The installed entry point, as a user calls it; ``--help`` must not import torch.
    code = (
        "import sys; from tirdtrack.cli.main import build_parser; build_parser(); "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", "tirdtrack --help imports torch; import it inside run()"


def test_parser_builds() -> None:
    assert build_parser().prog == "tirdtrack"


def test_os_errors_and_multiline_messages_become_one_line_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import tirdtrack.cli.inspect_cmd as inspect_cmd

    def denied(args: object) -> int:
        raise PermissionError(13, "Permission denied", "/data/seq/meta.json")

    monkeypatch.setattr(inspect_cmd, "run", denied)
    assert main(["inspect", "x"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err == "tirdtrack inspect: error: /data/seq/meta.json: Permission denied\n"

    def multiline(args: object) -> int:
        raise ValueError("c.yaml: not valid YAML: while parsing\n  in line 3\n  column 2")

    monkeypatch.setattr(inspect_cmd, "run", multiline)
    assert main(["inspect", "x"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert (
        err
        == "tirdtrack inspect: error: c.yaml: not valid YAML: while parsing in line 3 column 2\n"
    )
