"""The ``sawbench`` command line: a thin layer over the library.

Loading the commands takes a moment (pandas, matplotlib, ...); Ctrl-C in that moment ends
the ``sawbench`` program quietly with exit code 130 (nothing has started yet) instead of
printing a traceback from deep inside an import. :func:`sawbench.cli.main.main` restores
Python's own handler before running a command, so commands see ``KeyboardInterrupt`` as
usual. Importing this package from Python (tests, notebooks) changes no signal handler.
"""
import os as _os
import signal as _signal
import sys as _sys


def _running_as_the_command() -> bool:
    """True in the ``sawbench`` console script and in ``python -m sawbench.cli.main``."""
    first = _os.path.basename(_sys.argv[0]) if _sys.argv else ""
    return first == "sawbench" or (first == "-m" and "sawbench.cli.main" in " ".join(_sys.orig_argv))


if _running_as_the_command() and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, lambda *_: _os._exit(130))
