"""Running the hostile-input corpus (``cases.yaml``): each case one ``sawbench`` command.

A case passes when the command exits with the expected code, prints the expected message
fragment, shows no traceback, finishes within :data:`TIMEOUT_S`, peaks below
:data:`MAX_RSS_MIB` of memory, and leaves the campaign's own files as they were (unless
the case records something). :func:`run_all` runs every case, two at a time.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
INPUTS = HERE / "inputs"
CASES = HERE / "cases.yaml"
#: A case that runs longer is a hang.
TIMEOUT_S = 120.0
#: A case whose process peaks above this resident memory fails.
MAX_RSS_MIB = 1024
#: The campaign every case starts from (a fresh copy each).
BASE_PROTOCOLS = [INPUTS / "good_push.yaml", REPO / "protocols" / "rotation.yaml", REPO / "protocols" / "velocity.yaml",
                  REPO / "protocols" / "energy.yaml"]
OWN_FILES = ("campaign.yaml", "schedule.csv", "results.csv")


@dataclass
class Outcome:
    """What one case did."""

    case: str
    exit_code: int | None
    output: str
    seconds: float
    max_rss_mib: float
    verdict: str  # "clear error", "works", "traceback", "hang", "wrong exit code", "wrong message", ...

    @property
    def ok(self) -> bool:
        return self.verdict in ("clear error", "works")


def load_cases() -> list[dict]:
    """The cases of ``cases.yaml``."""
    cases = yaml.safe_load(CASES.read_text(encoding="utf-8"))
    ids = [c["id"] for c in cases]
    assert len(set(ids)) == len(ids), "case ids repeat"
    return cases


def sawbench_command() -> list[str]:
    """The ``sawbench`` console script of this interpreter's environment."""
    script = Path(sys.executable).parent / "sawbench"
    return [str(script)] if script.exists() else [sys.executable, "-c", "from sawbench.cli.main import main; main()"]


def base_campaign(folder: Path) -> Path:
    """Plan the corpus campaign in ``folder`` and record two push trials; returns it."""
    from sawbench.campaign import load_campaign, plan_campaign
    from sawbench.records.api import record_trial

    camp = plan_campaign(BASE_PROTOCOLS, ["a", "b"], folder / "campaign", seed=3)
    camp = load_campaign(camp.path)
    for tid in ("push-a-+x-79N-200ms-r1", "push-a-+x-79N-200ms-r2"):
        record_trial(camp, tid, {"fell": "no"})
    return camp.path


def _fingerprint(campaign: Path) -> dict[str, str]:
    """Hashes of the campaign's own files and of its stored records (not of SQLite's page layout)."""
    out = {}
    for name in OWN_FILES:
        p = campaign / name
        out[name] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "-"
    store = campaign / "store.sqlite"
    try:
        conn = sqlite3.connect(store.resolve().as_uri() + "?mode=ro", uri=True)
        rows = conn.execute("SELECT seq, trial_id, version, payload FROM records ORDER BY seq").fetchall()
        conn.close()
        out["records"] = hashlib.sha256(repr(rows).encode()).hexdigest()
    except sqlite3.DatabaseError:
        out["records"] = hashlib.sha256(store.read_bytes()).hexdigest() if store.is_file() else "-"
    return out


def _fill(text: str, where: dict[str, Path]) -> str:
    for key, value in where.items():
        text = text.replace("{" + key + "}", str(value))
    return text


def _args(cmd: str, where: dict[str, Path]) -> list[str]:
    import shlex
    return [_fill(a, where) for a in shlex.split(cmd)]


#: Runs ``argv[2:]`` as a child of a small process and writes the child's peak RSS (KiB) to
#: the pipe ``argv[1]``; ends as the child ended (its exit code, or the same signal). Linux
#: keeps a process's peak RSS across exec, and a process forked from the test runner starts
#: with the runner's pages resident; a child forked by this small launcher starts small, so
#: its peak is the command's own.
_LAUNCHER = """import os, signal, sys
fd = int(sys.argv[1])
pid = os.fork()
if pid == 0:
    os.close(fd)
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
os.write(fd, str(usage.ru_maxrss).encode())
if os.WIFSIGNALED(status):
    signal.signal(os.WTERMSIG(status), signal.SIG_DFL)
    os.kill(os.getpid(), os.WTERMSIG(status))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def _run(args: list[str], timeout: float) -> tuple[int | None, str, float, float]:
    """Run ``sawbench args``; (exit code or None on timeout, output, seconds, peak RSS in MiB)."""
    env = dict(os.environ, COLUMNS="120", NO_COLOR="1", MPLBACKEND="Agg")
    start = time.perf_counter()
    rss_read, rss_write = os.pipe()
    command = [sys.executable, "-S", "-c", _LAUNCHER, str(rss_write), *sawbench_command(), *args]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, env=env, start_new_session=True, pass_fds=(rss_write,))
    os.close(rss_write)
    timed_out = threading.Event()

    def _kill():
        timed_out.set()
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    timer = threading.Timer(timeout, _kill)
    timer.start()
    chunks = []
    try:
        for chunk in iter(lambda: proc.stdout.read(65536), b""):
            if sum(map(len, chunks)) < 1_000_000:
                chunks.append(chunk)
        _, status, _ = os.wait4(proc.pid, 0)
        peak_kib = os.read(rss_read, 64)
    finally:
        timer.cancel()
        proc.stdout.close()
        os.close(rss_read)
    proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - start
    output = b"".join(chunks).decode("utf-8", "replace")
    rss_mib = int(peak_kib) / 1024 if peak_kib else float("nan")
    return (None if timed_out.is_set() else proc.returncode), output, seconds, rss_mib


def run_case(case: dict, base: Path, scratch: Path, timeout: float = TIMEOUT_S) -> Outcome:
    """Run one case in its own copy of ``base`` under ``scratch``."""
    work = scratch / case["id"]
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    campaign = work / "campaign"
    shutil.copytree(base, campaign)
    where = {"inputs": INPUTS, "campaign": campaign, "work": work}
    if "setup_cmd" in case:
        code, out, _, _ = _run(_args(case["setup_cmd"], where), timeout)
        assert code == 0, f"{case['id']}: setup failed: {out}"
    if "sql" in case:
        conn = sqlite3.connect(campaign / "store.sqlite")
        conn.executescript(case["sql"])
        conn.close()
    for path, text in (case.get("write") or {}).items():
        p = Path(_fill(path, where))
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    for path, hexbytes in (case.get("write_bytes") or {}).items():
        Path(_fill(path, where)).write_bytes(bytes.fromhex(hexbytes))
    if "edit" in case:
        path, old, new = case["edit"]
        p = Path(_fill(path, where))
        p.write_text(p.read_text(encoding="utf-8").replace(old, new, 1), encoding="utf-8")
    if "remove" in case:
        Path(_fill(case["remove"], where)).unlink()
    if "fifo" in case:
        os.mkfifo(work / case["fifo"])
    if "device_link" in case:
        os.symlink("/dev/zero", work / case["device_link"])
    if "sparse" in case:
        name, mib = case["sparse"]
        with open(work / name, "wb") as fh:
            fh.truncate(int(mib) * 1024 * 1024)
    before = _fingerprint(campaign)
    code, output, seconds, rss = _run(_args(case["cmd"], where), timeout)
    verdict = _verdict(case, code, output, rss)
    if verdict in ("clear error", "works"):
        if not case.get("changes") and _fingerprint(campaign) != before:
            verdict = "changed the campaign"
        elif case.get("changes") and _fingerprint(campaign) == before:
            verdict = "stored nothing"
        elif "keeps_file" in case and not Path(_fill(case["keeps_file"], where)).is_file():
            verdict = "deleted a user's file"
    return Outcome(case["id"], code, output, seconds, rss, verdict)


def _verdict(case: dict, code: int | None, output: str, rss: float) -> str:
    if code is None:
        return "hang"
    if "Traceback" in output or code == 1:
        return "traceback"
    if rss > MAX_RSS_MIB:
        return "memory"
    if code != case["exit"]:
        return "wrong exit code"
    if case["message"].lower() not in output.lower():
        return "wrong message"
    return "clear error" if code != 0 else "works"


def run_all(scratch: Path, cases: list[dict] | None = None, workers: int = 2) -> list[Outcome]:
    """Run ``cases`` (default: all), ``workers`` at a time, in folders under ``scratch``."""
    cases = load_cases() if cases is None else cases
    base = base_campaign(scratch / "base")
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda c: run_case(c, base, scratch), cases))


def counts(outcomes: list[Outcome]) -> dict[str, int]:
    """Cases, clear errors, works, tracebacks, hangs and other failures."""
    out = {"cases": len(outcomes), "clear errors": 0, "works": 0, "tracebacks": 0, "hangs": 0, "other failures": 0}
    for o in outcomes:
        key = {"clear error": "clear errors", "works": "works", "traceback": "tracebacks", "hang": "hangs"}.get(
            o.verdict, "other failures")
        out[key] += 1
    return out
