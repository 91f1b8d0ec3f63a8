"""The search's GPL dependency is an optional extra: without it a search says what to install."""
from __future__ import annotations

import sys

import pytest

from sawbench.errors import NotAvailable
from sawbench.protocols import PushSearch
from sawbench.search import SearchDesign
from sawbench.search import design as design_module


def test_without_questplus_a_search_names_the_extra(monkeypatch):
    design_module._questplus_class.cache_clear()
    monkeypatch.setitem(sys.modules, "questplus", None)  # an import of it now fails
    monkeypatch.setitem(sys.modules, "questplus.qp", None)
    try:
        with pytest.raises(NotAvailable, match=r"sawbench\[search\]"):
            SearchDesign(PushSearch(budget=7, stop_width_ns=1.0), 200.0, (79.0, 214.0))
    finally:
        design_module._questplus_class.cache_clear()


def test_importing_sawbench_search_does_not_import_questplus():
    import subprocess
    code = "import sys, sawbench.search, sawbench.report; print('questplus' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
