"""Fixtures shared by every test folder."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from paths import PROTOCOLS, REPO, SHARED  # noqa: F401

os.environ.setdefault("MPLBACKEND", "Agg")

# hypothesis: the same examples on every run (derandomized) and no wall-clock limits, since the
# suite runs on loaded machines; SAWBENCH_HYPOTHESIS_PROFILE=explore draws new examples each run.
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("SAWBENCH_HYPOTHESIS_PROFILE", "ci"))


def pytest_collection_modifyitems(session, config, items):
    """The modules that hold a ``slow`` test run first, each kept whole (its module fixtures
    are made once), so that the workers of ``pytest -n`` start on the long tests and finish
    together instead of one of them ending on a long test alone."""
    slow = {getattr(item, "module", None) for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: getattr(item, "module", None) not in slow)  # a stable sort: the order within each part is kept


SMALL_PUSH = """\
test: push
name: push
directions: ["+x", "-y"]
forces: [{force_n: 79}, {mass_kg: 12}]
durations_ms: [200, 400]
trials_per_condition: 3
"""


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture
def shared() -> Path:
    """The read-only folder of third-party models and the paper (skip when absent)."""
    if not SHARED.is_dir():
        pytest.skip("../shared (third-party models) is not available")
    return SHARED


@pytest.fixture
def small_push(tmp_path) -> Path:
    """A small push protocol: 2 directions x 2 forces x 2 durations x 3 trials."""
    p = tmp_path / "small_push.yaml"
    p.write_text(SMALL_PUSH)
    return p


@pytest.fixture
def small_campaign(tmp_path, small_push):
    """A planned campaign of the small push protocol for controllers a and b."""
    from sawbench.campaign import plan_campaign
    return plan_campaign([small_push], ["a", "b"], tmp_path / "camp", seed=1)


#: Debian's browser (``apt-get install chromium``); playwright's own download is never used.
CHROMIUM = Path(os.environ.get("SAWBENCH_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--no-first-run", "--disable-sync", "--disable-quic"]


@pytest.fixture(scope="module")
def browser():
    """Debian's headless Chromium driven by playwright (skipped if either is missing).

    One per test module: while playwright's event loop is open, the worker thread of its
    default executor (``asyncio_0``, not a daemon) may be alive, and beside a working thread a
    report draws in one process (it never forks then, see ``sawbench.report.render.background``).
    Closed after each module, it leaves the tests that follow to exercise the forked processes."""
    sync_api = pytest.importorskip("playwright.sync_api")
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()
