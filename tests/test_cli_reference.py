"""docs/cli.md is generated from the parsers and must be current."""

from pathlib import Path

from pbd.cli import build_parser, cli_reference

DOC = Path(__file__).resolve().parent.parent / "docs" / "cli.md"


def test_cli_reference_is_current():
    assert DOC.read_text(encoding="utf-8") == cli_reference(), (
        "docs/cli.md is stale: regenerate with "
        "python -c 'from pbd.cli import cli_reference; print(cli_reference(), end=\"\")' > docs/cli.md"
    )


def test_every_documented_command_is_registered():
    names = set(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    expected = {
        "import",
        "info",
        "layout",
        "synth",
        "segment",
        "train-tactile",
        "evaluate-segmentation",
        "render",
        "targets",
        "execute",
        "evaluate",
        "replay",
        "run",
        "batch",
    }
    assert expected <= names, f"missing subcommands: {sorted(expected - names)}"
