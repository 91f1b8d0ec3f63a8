"""Every option of every ``sawbench`` command is documented.

The typer app (:data:`sawbench.cli.main.app`) is walked command by command (``device``'s
subcommands included). Each long option name (``--figure-format``; a flag's ``--no-...``
form too) must appear, as a whole word, either in the README's CLI reference row of that
command, or in a section of a ``docs/*.md`` page (a heading and the text up to the next
heading) that names the command as ``sawbench COMMAND`` (``sawbench device fire`` for a
subcommand). Short aliases (``-o``) are listed by ``--help`` and need no prose.
"""
from __future__ import annotations

import re
from functools import lru_cache

import pytest
import typer

from paths import REPO
from sawbench.cli.main import app


def _walk(cmd, path=()):
    yield path, cmd
    for name, sub in sorted((getattr(cmd, "commands", None) or {}).items()):
        yield from _walk(sub, path + (name,))


def _long_options(cmd) -> list[str]:
    names = []
    for p in cmd.params:
        if p.param_type_name == "option":
            names += [o for o in list(p.opts) + list(p.secondary_opts) if o.startswith("--")]
    return [n for n in names if n != "--help"]


COMMANDS = [(path, _long_options(cmd)) for path, cmd in _walk(typer.main.get_command(app))]
CASES = [(" ".join(path), option) for path, options in COMMANDS for option in options]


def _word(text: str, option: str) -> bool:
    return re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", text) is not None


@lru_cache
def _readme_rows() -> list[str]:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = readme.split("## CLI reference", 1)[1].split("\n## ", 1)[0]
    return [ln for ln in section.splitlines() if ln.startswith("| `sawbench")]


@lru_cache
def _doc_sections() -> list[str]:
    sections = []
    for page in sorted((REPO / "docs").glob("*.md")):
        sections += re.split(r"\n(?=#{1,6} )", page.read_text(encoding="utf-8"))
    return sections


def _names_command(text: str, command: str) -> bool:
    words = r"\s+".join(re.escape(w) for w in command.split())
    return re.search(rf"sawbench\s+{words}(?![\w-])", text) is not None


def _documented(command: str, option: str) -> bool:
    """True when ``option`` of ``command`` ("" for the root) appears where the module docstring says."""
    words = command.split()
    rows = [r for r in _readme_rows()
            if not words or (_names_command(r, words[0]) and all(_word(r, w) for w in words[1:]))]
    if any(_word(r, option) for r in rows):
        return True
    return bool(words) and any(_word(s, option) for s in _doc_sections() if _names_command(s, command))


def test_the_walk_sees_every_command_and_their_options():
    names = {" ".join(path) for path, _ in COMMANDS}
    assert {"plan", "record", "report", "simulate", "device fire", "demo"} <= names
    assert ("report", "--figure-format") in CASES and ("simulate", "--no-progress") in CASES
    assert ("", "--version") in CASES


@pytest.mark.parametrize("command, option", CASES, ids=[f"{c or 'sawbench'} {o}" for c, o in CASES])
def test_option_is_documented(command, option):
    usage = " ".join(["sawbench", command, option]).replace("  ", " ")
    assert _documented(command, option), (
        f"`{usage}` is in no doc: add it to the README's CLI reference row of the command, or to a "
        f"docs/*.md section that names `sawbench {command}`")


def test_an_undocumented_option_is_caught():
    assert not _documented("report", "--no-such-option")
    # an option documented for one command does not count for another
    assert _documented("plan", "--seed") and not _documented("status", "--seed")
