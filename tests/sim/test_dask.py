"""Trials on a real Dask cluster (scheduler and workers as separate processes on loopback)
give the same records as a local run."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("dask.distributed")

from sawbench.campaign import plan_campaign
from sawbench.errors import SimulationError
from sawbench.records import Store
from sawbench.sim import runner

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import toy_robots as toys  # noqa: E402

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_cli() -> str:
    exe = Path(sys.executable).parent / "dask"
    if not exe.exists():
        pytest.skip("the dask command is not installed next to this Python")
    return str(exe)


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """``tcp://127.0.0.1:PORT`` of a scheduler with 2 single-threaded workers."""
    from dask.distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    logs = tmp_path_factory.mktemp("dask")
    dask = _dask_cli()
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", "127.0.0.1:0"], env=env,
                              stdout=open(logs / "scheduler.log", "w"), stderr=subprocess.STDOUT,
                              start_new_session=True)]
    try:
        procs.append(subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "2",
                                       "--nthreads", "1", "--dashboard-address", "127.0.0.1:0"], env=env,
                                      stdout=open(logs / "worker.log", "w"), stderr=subprocess.STDOUT,
                                      start_new_session=True))
        deadline = time.monotonic() + 90
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(2, timeout=60)
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    pytest.fail("dask cluster did not start:\n" + (logs / "scheduler.log").read_text()
                                + (logs / "worker.log").read_text())
                time.sleep(0.5)
        yield address
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def _campaign(tmp_path, name):
    proto = tmp_path / "push.yaml"
    proto.write_text("test: push\ndirections: ['+x', '-y']\nforces: [{force_n: 5}, {force_n: 150}]\n"
                     "durations_ms: [300]\ntrials_per_condition: 1\nstop_rule: escalation\nsettle_s: 0.5\n"
                     "recovery_window_s: 2\nsim: {push_onset_jitter_s: 0.2}\n")
    return plan_campaign([proto], ["zero"], tmp_path / name, seed=11)


def _records(path):
    with Store.open(path) as st:
        return {t: r.model_dump(exclude={"recorded_at", "campaign_id"}) for t, r in st.current().items()}


def test_dask_cluster_gives_the_local_records(tmp_path, dask_cluster):
    profile = str(toys.write_post(tmp_path / "post"))
    local, remote = _campaign(tmp_path, "local"), _campaign(tmp_path, "remote")
    assert len(local.schedule) == 4
    runner.simulate_campaign(local.path, robot=profile, controller="toy_robots:ZeroController", progress=False)
    summary = runner.simulate_campaign(remote.path, robot=profile, controller="toy_robots:ZeroController",
                                       progress=False, scheduler=dask_cluster)
    assert summary.workers == 2 and summary.scheduler == dask_cluster
    a, b = _records(local.path), _records(remote.path)
    assert a == b
    assert sorted((r["fell"], r["status"]) for r in a.values()) == [(False, "done"), (False, "done"),
                                                                    (True, "done"), (True, "done")]


def test_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    from sawbench.sim import executors
    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT_S", 2.0)
    c = _campaign(tmp_path, "c")
    with pytest.raises(SimulationError, match="cannot reach the Dask scheduler"):
        runner.simulate_campaign(c.path, robot=str(toys.write_post(tmp_path / "post")),
                                 controller="toy_robots:ZeroController",
                                 progress=False, scheduler=f"tcp://127.0.0.1:{_free_port()}")
