"""Worker pools (start method, pre-warmed workers) and the per-process cache of robots."""
from __future__ import annotations

import multiprocessing
import os
import sys
from pathlib import Path

import pytest

from sawbench.errors import SimulationError
from sawbench.sim import executors, worker

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots, also for worker processes
import toy_robots as toys  # noqa: E402

GLIDE = "toy_robots:GliderController"


@pytest.fixture
def empty_cache():
    worker._CACHE.clear()
    yield
    worker._CACHE.clear()


def test_start_method_is_fork_on_linux_and_can_be_overridden(monkeypatch):
    monkeypatch.delenv("SAWBENCH_START_METHOD", raising=False)
    assert executors.start_method() == ("fork" if sys.platform.startswith("linux") else "spawn")
    monkeypatch.setenv("SAWBENCH_START_METHOD", "spawn")
    assert executors.start_method() == "spawn"
    monkeypatch.setenv("SAWBENCH_START_METHOD", "threads")
    with pytest.raises(SimulationError, match="SAWBENCH_START_METHOD='threads'"):
        executors.start_method()


def test_cache_keeps_the_most_recently_used_pairs(tmp_path, monkeypatch, empty_cache):
    monkeypatch.setattr(worker, "CACHED_PAIRS", 2)
    a, b, c = (str(toys.write_glider(tmp_path / n)) for n in "abc")
    first = worker._load(a, GLIDE)
    second = worker._load(b, GLIDE)
    assert first.robot is not second.robot          # a robot per pair
    assert worker._load(a, GLIDE) is first           # a hit: nothing rebuilt; a is now the most recent
    worker._load(c, GLIDE)                           # the cache is full: b, the least recent, goes
    assert worker.cached_pairs() == [(a, GLIDE), (c, GLIDE)]
    assert worker._load(a, GLIDE) is first
    assert worker._load(b, GLIDE) is not second      # rebuilt


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="the platform cannot fork")
def test_a_forked_pool_starts_with_the_warmed_pairs(tmp_path, monkeypatch, empty_cache):
    monkeypatch.setenv("SAWBENCH_START_METHOD", "fork")
    profile = str(toys.write_glider(tmp_path / "g"))
    # a pair that cannot be built does not break the pool: its trials report the error
    warm = [(profile, GLIDE), (str(tmp_path / "missing.yaml"), GLIDE)]
    with executors.make_executor(2, warm=warm) as (pool, slots):
        assert slots == 2
        assert worker.cached_pairs() == [(profile, GLIDE)]   # built once, here
        results = [pool.submit(worker.cached_pairs).result() for _ in range(4)]
        pids = {pool.submit(executors._ready).result() for _ in range(4)}
    assert results == [[(profile, GLIDE)]] * 4
    assert os.getpid() not in pids


@pytest.mark.slow
def test_a_spawned_pool_builds_the_warmed_pairs_in_each_worker(tmp_path, monkeypatch, empty_cache):
    monkeypatch.setenv("SAWBENCH_START_METHOD", "spawn")
    profile = str(toys.write_glider(tmp_path / "g"))
    with executors.make_executor(2, warm=[(profile, GLIDE)]) as (pool, _):
        assert worker.cached_pairs() == []                    # nothing built here
        assert pool.submit(worker.cached_pairs).result() == [(profile, GLIDE)]
