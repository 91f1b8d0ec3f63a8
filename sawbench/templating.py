"""The jinja2 environment for sheets, reports and forms.

Templates live in ``reports/templates/`` of the source tree; the installed package
carries the same folder as ``sawbench/_templates`` (a link in the source tree, copied
into wheels), so both a checkout and an installed sawbench find them.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import jinja2

_HERE = Path(__file__).resolve().parent


def template_dirs() -> list[Path]:
    """Folders searched for templates, first match wins."""
    dirs = [_HERE.parent / "reports" / "templates", _HERE / "_templates"]
    return [d for d in dirs if d.is_dir()]


@lru_cache(maxsize=None)
def environment() -> jinja2.Environment:
    """The shared jinja2 environment (HTML autoescaping on)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(d) for d in template_dirs()]),
        autoescape=jinja2.select_autoescape(["html", "j2", "htm"]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    return env


def render(name: str, **context) -> str:
    """Render template ``name`` with ``context``."""
    return environment().get_template(name).render(**context)
