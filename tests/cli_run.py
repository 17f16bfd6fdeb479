"""Run the climbcap CLI in-process for tests."""

from __future__ import annotations

from climbcap.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``main(argv)``; argparse exits count too."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err
