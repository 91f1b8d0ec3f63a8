"""The one error hierarchy of sawbench.

Library code raises these; the command-line entry point translates them once into a
clear message and a non-zero exit code. Any other exception is a bug and keeps its
traceback.
"""
from __future__ import annotations


class SawbenchError(Exception):
    """Base of every error a user can cause and fix (bad input, missing file, ...)."""

    exit_code = 2


class ValidationError(SawbenchError):
    """Input data (protocol, record, CSV, log) does not satisfy its schema.

    ``problems`` holds one human-readable line per problem, each naming the file,
    line and field where known.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        self.problems = list(problems or [])
        full = message if not self.problems else message + "\n" + "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(full)


class LookupFailed(SawbenchError):
    """A name (controller, robot, trial, ...) is unknown; the message lists valid names."""

    def __init__(self, kind: str, name: str, available: list[str] | tuple[str, ...] = ()):
        choices = ", ".join(sorted(available)) if available else "none"
        super().__init__(f"unknown {kind} {name!r}; available: {choices}")
        self.kind, self.name, self.available = kind, name, list(available)


class CampaignError(SawbenchError):
    """A campaign folder is missing, incomplete, or would be overwritten."""


class StoreError(SawbenchError):
    """The record store cannot be read or written (version, lock, corruption)."""


class StoreBusy(StoreError):
    """Another process holds the store's write lock; retrying later will succeed."""


class SimulationError(SawbenchError):
    """A simulated trial could not be run (model, profile or numerical failure)."""


class NotAvailable(SawbenchError):
    """An optional part of sawbench needs an extra that is not installed."""

    def __init__(self, what: str, extra: str):
        super().__init__(f"{what} needs the optional extra: pip install 'sawbench[{extra}]'")


class SawbenchWarning(UserWarning):
    """Something the user should know that did not stop the command (the command line prints
    it as ``warning: ...`` on stderr): a store's foreign log moved aside, a damaged derived
    table read around."""


def brief(value: object, limit: int = 60) -> str:
    """``repr(value)`` for a message, cut to about ``limit`` characters with the full length
    named, so that an over-long input (a 5 000-digit number, a pasted file) is never echoed whole."""
    text = value if isinstance(value, str) else repr(value)
    if len(text) <= limit:
        return repr(text) if isinstance(value, str) else text
    shown = repr(text[:limit]) if isinstance(value, str) else text[:limit]
    return f"{shown}… ({len(text):,} characters)"
