"""Fixtures of the browser-form tests: a small push campaign, a test client, a live server."""
from __future__ import annotations

import re
import shutil
import socket
import subprocess
import threading
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("multipart")

from sawbench.campaign import plan_campaign  # noqa: E402

warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")

#: 2 directions x 2 forces x 1 duration x 3 repeats = 12 trials for controller "a",
#: tested in ascending impulse per direction with the paper's first-failure stop rule.
SMALL_PUSH = """\
schema_version: 1
test: push
name: push
directions: ["+x", "-y"]
forces: [{force_n: 79}, {force_n: 100}]
durations_ms: [200]
trials_per_condition: 3
stop_rule: first_failure
order: ascending_impulse
rope_height_m: 1.22
max_impulse_ns: 130
settle_s: 3.0
recovery_window_s: 5.0
"""

VELOCITY = """\
schema_version: 2
test: velocity
name: velocity
velocity_x_m_s: 1.0
duration_s: 10
trials: 2
"""

#: The energy of the velocity walks above (the paper's energy per metre is measured on the same walk).
ENERGY = """\
schema_version: 2
test: energy
name: energy
velocity_x_m_s: 1.0
duration_s: 10
trials: 2
share_velocity_walk: true
"""

ROTATION = """\
schema_version: 1
test: rotation
name: rotation
omega_rad_s: 0.5
durations_s: [5]
circle_diameter_m: 0.6096
trials: 2
settle_after_s: 2.0
"""


@pytest.fixture(scope="session")
def _template_campaigns(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("serve-templates")
    (root / "push.yaml").write_text(SMALL_PUSH)
    (root / "rotation.yaml").write_text(ROTATION)
    (root / "velocity.yaml").write_text(VELOCITY)
    (root / "energy.yaml").write_text(ENERGY)
    return {
        "floor": plan_campaign([root / "push.yaml", root / "rotation.yaml", root / "velocity.yaml", root / "energy.yaml"],
                               ["a", "b"], root / "floor").path,
        "push": plan_campaign([root / "push.yaml"], ["a"], root / "push-campaign").path,
        "mixed": plan_campaign([root / "push.yaml", root / "rotation.yaml"], ["a", "b"], root / "mixed").path,
    }


@pytest.fixture
def push_campaign(_template_campaigns, tmp_path) -> Path:
    """A fresh copy of the 12-trial push campaign (copying is much cheaper than planning)."""
    return Path(shutil.copytree(_template_campaigns["push"], tmp_path / "c"))


@pytest.fixture
def mixed_campaign(_template_campaigns, tmp_path) -> Path:
    """Push (12 trials) and rotation (2 trials) for controllers a and b."""
    return Path(shutil.copytree(_template_campaigns["mixed"], tmp_path / "m"))


@pytest.fixture
def floor_campaign(_template_campaigns, tmp_path) -> Path:
    """Push (12 trials), rotation (2) and velocity (2, measuring energy) for controllers a and b, as on the lab floor."""
    return Path(shutil.copytree(_template_campaigns["floor"], tmp_path / "f"))


def copy_campaign(template: Path, dest: Path) -> Path:
    """Copy a planned campaign folder (its store included)."""
    return Path(shutil.copytree(template, dest))


CSRF_RE = re.compile(r'name="csrf" value="([0-9a-f]+)"')


def csrf_of(html: str) -> str:
    """The CSRF token of the form in a page."""
    m = CSRF_RE.search(html)
    assert m, "page has no form with a CSRF token"
    return m.group(1)


@pytest.fixture
def client_for():
    """``client_for(campaign_dir, **create_app_kwargs)`` -> a TestClient (closed afterwards)."""
    from fastapi.testclient import TestClient

    from sawbench.serve import create_app
    made = []

    def make(campaign_dir, require_token=False, token=None, **kw):
        c = TestClient(create_app(campaign_dir, require_token=require_token, token=token, **kw))
        made.append(c)
        return c

    yield make
    for c in made:
        c.close()


def own_address() -> str | None:
    """A non-loopback IPv4 address of this machine (None if it has none)."""
    try:
        out = subprocess.run(["hostname", "-I"], capture_output=True, text=True, timeout=5).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    for a in out.split():
        if re.fullmatch(r"\d+\.\d+\.\d+\.\d+", a) and not a.startswith("127."):
            return a
    return None


@contextmanager
def live_server(app, host: str = "127.0.0.1", port: int = 0):
    """Run ``app`` under uvicorn in a thread on ``port`` of ``host`` (0: a free one); yields the base URL."""
    import httpx
    import uvicorn
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(16)
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off", access_log=False))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    url = f"http://{host}:{port}"
    deadline = time.monotonic() + 20  # a bound on waiting, not an assertion on speed
    while True:
        try:
            httpx.get(url + "/static/serve.css", timeout=2)
            break
        except httpx.TransportError:
            if time.monotonic() > deadline or not thread.is_alive():
                raise RuntimeError(f"uvicorn did not start on {url}")
            time.sleep(0.05)
    try:
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


def pytest_collection_modifyitems(items):
    # starlette's test client warns about its httpx backend; not a problem of sawbench
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.filterwarnings("ignore:Using `httpx` with `starlette.testclient`"))
