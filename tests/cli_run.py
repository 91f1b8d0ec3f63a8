"""Running the command line in a test as ``sawbench`` runs it (importable as ``cli_run``)."""
from __future__ import annotations

from sawbench.cli.main import main


def run_cli(argv, capsys) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``sawbench ARGV`` (errors translated as for a user)."""
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err
