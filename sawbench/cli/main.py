"""Entry point of the ``sawbench`` command: builds the typer app, translates errors once.

Each command (group) lives in its own module of this package and adds itself with
``register(app)``. Library errors (:class:`sawbench.errors.SawbenchError`) become a
message on stderr and exit code 2; anything else is a bug and keeps its traceback.
"""
from __future__ import annotations

import importlib
import signal
import sys
import warnings

import typer
from rich.console import Console
from rich.markup import escape

from .. import __version__
from ..errors import SawbenchError, SawbenchWarning

app = typer.Typer(
    name="sawbench", no_args_is_help=True, add_completion=False, rich_markup_mode="markdown",
    help="Repeatable, quantitative evaluation of humanoid standing-and-walking controllers, on the robot "
         "and in MuJoCo.\n\nExample: `sawbench plan protocols/push.yaml --controller a --out out/c`",
)
err_console = Console(stderr=True)


def _hide_flag_types() -> None:
    """Show no type beside a flag in ``--help`` (recent typer prints ``<bool>`` there, which says
    nothing a flag's name does not). A no-op where typer has no such hook; tests/test_cli_help.py
    checks every command's help."""
    option = getattr(typer.core, "TyperOption", None)
    original = getattr(option, "display_type_rich", None)
    if original is None or getattr(original, "_sawbench", False):
        return

    def display_type_rich(self, ctx):
        return None if getattr(self, "is_flag", False) else original(self, ctx)

    display_type_rich._sawbench = True
    option.display_type_rich = display_type_rich


_hide_flag_types()

#: Modules adding commands, in help order: (module, typer-group name or None).
COMMAND_MODULES = [
    ("plan", None), ("validate", None), ("schema", None), ("record", None), ("status", None),
    ("history", None), ("export", None), ("report", None), ("simulate", None), ("trace", None), ("serve", None),
    ("device", "device"), ("demo", None), ("train", None),
]


def _version(value: bool):
    if value:
        typer.echo(f"sawbench {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")):
    """sawbench."""


#: Groups that import little, registered alone when the program runs one of their commands
#: (``sawbench device status``), so it does not load every other command's libraries.
LIGHT_GROUPS = ("device",)


def _only_group() -> str | None:
    from . import _running_as_the_command

    first = sys.argv[1] if len(sys.argv) > 1 else ""
    running = __name__ == "__main__" or _running_as_the_command()  # python -m sawbench.cli.main, or sawbench
    return first if first in LIGHT_GROUPS and running else None


def _register_all() -> None:
    """Add every command module's commands (only the group run, for a light one); an import
    error is a bug and is raised."""
    only = _only_group()
    for module, group in COMMAND_MODULES:
        if only is not None and group != only:
            continue
        mod = importlib.import_module(f"{__package__}.{module}")
        if group:
            app.add_typer(mod.app, name=group)
        else:
            mod.register(app)


_register_all()


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    """A :class:`SawbenchWarning` as one ``warning: ...`` line on stderr (its text as text, never
    markup); any other warning as Python shows it."""
    if issubclass(category, SawbenchWarning):
        err_console.print(f"[bold yellow]warning:[/] {escape(str(message))}", markup=True, highlight=False,
                          soft_wrap=True)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> None:
    """Run the command line.

    Usage errors are printed by typer with exit code 2; library errors
    (:class:`SawbenchError`) and file-system errors on paths the user gave become one
    message on stderr and exit code 2. Returns normally on success.
    """
    if signal.getsignal(signal.SIGINT) not in (signal.SIG_IGN, signal.default_int_handler):
        signal.signal(signal.SIGINT, signal.default_int_handler)  # see sawbench.cli: loading is over
    warnings.showwarning = _show_warning
    warnings.simplefilter("always", SawbenchWarning)
    try:
        app(args=argv, prog_name="sawbench", standalone_mode=True)
    except SystemExit as exc:
        if exc.code in (0, None):
            return
        raise
    except SawbenchError as exc:
        # the message quotes user input (values, ids, paths): printed as text, never as markup
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", markup=True, highlight=False, soft_wrap=True)
        sys.exit(exc.exit_code)
    except OSError as exc:  # a path the user named: missing, a directory, not writable, ...
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        err_console.print(f"[bold red]error:[/] {escape(str(exc.strerror or exc) + where)}", markup=True,
                          highlight=False)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
