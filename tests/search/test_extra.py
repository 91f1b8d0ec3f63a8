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


def test_estimates_from_recorded_outcomes_need_no_questplus(monkeypatch):
    search = PushSearch(budget=7, stop_width_ns=1.0)
    history = [(150.0, True), (190.0, False), (170.0, True), (180.0, False), (176.0, True)]
    with_extra = SearchDesign.replay(search, 200.0, (79.0, 214.0), history).estimate()
    design_module._questplus_class.cache_clear()
    monkeypatch.setitem(sys.modules, "questplus", None)  # what a report does on a machine without the extra
    monkeypatch.setitem(sys.modules, "questplus.qp", None)
    try:
        design = SearchDesign.replay(search, 200.0, (79.0, 214.0), history, choose=False)
        assert design.estimate() == with_extra
        with pytest.raises(ValueError, match="only estimates"):
            design.next_force()
    finally:
        design_module._questplus_class.cache_clear()
