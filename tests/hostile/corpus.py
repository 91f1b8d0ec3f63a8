"""Running the hostile-input corpus (``cases.yaml``): each case one ``sawbench`` command.

A case passes when the command exits with the expected code, prints the expected message
fragment (and not a fragment it must never print), shows no traceback, and leaves the
campaign's own files as they were (unless the case records something).

Most cases run in this process (``sawbench.cli.main.main`` with its output captured), the
fast way. A case marked ``own_process: true`` is one where a regression would hang, exhaust
memory or need signals (YAML bombs, FIFOs, sparse files, a million-row import, a pickle
bomb); it runs as a ``sawbench`` subprocess that is killed after :data:`TIMEOUT_S` and must
peak below :data:`MAX_RSS_MIB` of memory. :func:`run_all` runs the own-process cases two at a
time in the background while the others run here, one after the other.
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import traceback
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

from hostile import setups

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
INPUTS = HERE / "inputs"
CASES = HERE / "cases.yaml"
#: A case run in its own process that runs longer is a hang.
TIMEOUT_S = 120.0
#: A case run in its own process whose process peaks above this resident memory fails.
MAX_RSS_MIB = 1024
#: The campaign every case starts from (a fresh copy each).
BASE_PROTOCOLS = [INPUTS / "good_push.yaml", REPO / "protocols" / "rotation.yaml", REPO / "protocols" / "velocity.yaml",
                  REPO / "protocols" / "energy.yaml"]
OWN_FILES = ("campaign.yaml", "schedule.csv", "results.csv")
#: The environment every case runs with (wide enough that no message wraps).
ENV = {"COLUMNS": "120", "NO_COLOR": "1", "MPLBACKEND": "Agg"}


@dataclass
class Outcome:
    """What one case did (``max_rss_mib`` is NaN for a case run in this process)."""

    case: str
    exit_code: int | None
    output: str
    seconds: float
    max_rss_mib: float
    verdict: str  # "clear error", "works", "traceback", "hang", "wrong exit code", "wrong message", ...
    own_process: bool = False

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


def stored_records(store: Path) -> list[tuple] | None:
    """The records in the store file itself (never a log beside it), or None when it cannot be read."""
    if not store.is_file():
        return None
    try:
        conn = sqlite3.connect(store.resolve().as_uri() + "?mode=ro&immutable=1", uri=True)
        try:
            return conn.execute("SELECT seq, trial_id, version, payload FROM records ORDER BY seq").fetchall()
        finally:
            conn.close()
    except sqlite3.DatabaseError:
        return None


def _fingerprint(campaign: Path) -> dict[str, str]:
    """Hashes of the campaign's own files and of its stored records (not of SQLite's page layout)."""
    out = {}
    for name in OWN_FILES:
        p = campaign / name
        out[name] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "-"
    store = campaign / "store.sqlite"
    rows = stored_records(store)
    if rows is not None:
        out["records"] = hashlib.sha256(repr(rows).encode()).hexdigest()
    else:
        out["records"] = hashlib.sha256(store.read_bytes()).hexdigest() if store.is_file() else "-"
    return out


def _fill(text: str, where: dict[str, Path | str]) -> str:
    for key, value in where.items():
        text = text.replace("{" + key + "}", str(value))
    return text


def _args(cmd: str, where: dict[str, Path | str]) -> list[str]:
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
    """Run ``sawbench args`` as a process; (exit code or None on timeout, output, seconds, peak RSS in MiB)."""
    env = dict(os.environ, **ENV)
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


#: The command line runs here one case at a time (its output is captured through sys.stdout, and
#: warnings are caught process-wide), and so does the setup of every case.
_HERE_LOCK = threading.RLock()


def _run_here(args: list[str]) -> tuple[int, str, float, float]:
    """Run ``sawbench args`` in this process: (exit code, output, seconds, NaN). An exception that
    is not a ``SystemExit`` is a traceback (exit code 1), as it would be from the command."""
    from sawbench.cli.main import main

    out = io.StringIO()
    saved = {k: os.environ.get(k) for k in ENV}
    start = time.perf_counter()
    with _HERE_LOCK:
        os.environ.update(ENV)
        try:
            with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                try:
                    main(args)
                    code = 0
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                except Exception:  # noqa: BLE001 -- what the command would print as a traceback
                    out.write(traceback.format_exc())
                    code = 1
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return code, out.getvalue(), time.perf_counter() - start, float("nan")


def _prepare(case: dict, campaign: Path, work: Path, where: dict) -> None:
    """Everything a case sets up before its command (see the header of cases.yaml)."""
    if "setup_cmd" in case:
        code, out, _, _ = _run_here(_args(case["setup_cmd"], where))
        assert code == 0, f"{case['id']}: setup failed: {out}"
    if "setup" in case:
        getattr(setups, case["setup"].replace("-", "_"))(campaign, work)
    if "sql" in case:
        conn = sqlite3.connect(campaign / "store.sqlite")
        conn.executescript(case["sql"])
        conn.close()
    for path, text in (case.get("write") or {}).items():
        p = Path(_fill(path, where))
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(_fill(text, where), encoding="utf-8", newline="")
    for path, hexbytes in (case.get("write_bytes") or {}).items():
        Path(_fill(path, where)).write_bytes(bytes.fromhex(hexbytes))
    if "edit" in case:
        path, old, new = case["edit"]
        p = Path(_fill(path, where))
        text = p.read_text(encoding="utf-8")
        assert old in text, f"{case['id']}: {old!r} is not in {p}"
        p.write_text(text.replace(old, new, 1), encoding="utf-8")
    if "lines" in case:
        setups.edit_lines(Path(_fill(case["lines"][0], where)), *case["lines"][1:])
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
    if "rows" in case:
        name, n, template = case["rows"]
        with open(work / name, "w", encoding="utf-8") as fh:
            fh.write(template.split("|")[0] + "\n")
            fh.writelines(template.split("|")[1].format(i=i) + "\n" for i in range(int(n)))


def run_case(case: dict, base: Path, scratch: Path, timeout: float = TIMEOUT_S) -> Outcome:
    """Run one case in its own copy of ``base`` under ``scratch``."""
    work = scratch / case["id"]
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    campaign = work / "campaign"
    shutil.copytree(base, campaign)
    where = {"inputs": INPUTS, "campaign": campaign, "work": work, "digits5000": "1" * 5000}
    with _HERE_LOCK:
        _prepare(case, campaign, work, where)
        before = _fingerprint(campaign)
    own = bool(case.get("own_process"))
    code, output, seconds, rss = _run(_args(case["cmd"], where), timeout) if own else _run_here(_args(case["cmd"], where))
    verdict = _verdict(case, code, output, rss)
    if verdict in ("clear error", "works"):
        verdict = _after(case, campaign, before, where) or verdict
    return Outcome(case["id"], code, output, seconds, rss, verdict, own)


def _after(case: dict, campaign: Path, before: dict, where: dict) -> str | None:
    """What the command left behind, judged: None when it is as the case expects."""
    if not case.get("changes") and _fingerprint(campaign) != before:
        return "changed the campaign"
    if case.get("changes") and _fingerprint(campaign) == before:
        return "stored nothing"
    if "keeps_file" in case and not Path(_fill(case["keeps_file"], where)).is_file():
        return "deleted a user's file"
    if "keeps_text" in case:
        path, text = case["keeps_text"]
        p = Path(_fill(path, where))
        if not p.is_file() or text not in p.read_text(encoding="utf-8", errors="replace"):
            return "changed a user's file"
    if "records" in case:
        rows = stored_records(campaign / "store.sqlite") or []
        if len(rows) != int(case["records"]):
            return f"{len(rows)} records in the store, expected {case['records']}"
    if "csv_cells" in case:
        path, rows, columns = case["csv_cells"]
        problem = setups.csv_shape(Path(_fill(path, where)), int(rows), int(columns))
        if problem:
            return problem
    return None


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
    if case.get("absent") and _fill(case["absent"], {"digits5000": "1" * 5000}) in output:
        return "printed what it must not"
    return "clear error" if code != 0 else "works"


def run_all(scratch: Path, cases: list[dict] | None = None, workers: int = 2) -> list[Outcome]:
    """Run ``cases`` (default: all) in folders under ``scratch``: the own-process ones ``workers``
    at a time in the background, the others here meanwhile; outcomes in the order of the cases."""
    cases = load_cases() if cases is None else cases
    base = base_campaign(scratch / "base")
    with ThreadPoolExecutor(workers) as pool:
        apart = {c["id"]: pool.submit(run_case, c, base, scratch) for c in cases if c.get("own_process")}
        here = {c["id"]: run_case(c, base, scratch) for c in cases if not c.get("own_process")}
        return [apart[c["id"]].result() if c["id"] in apart else here[c["id"]] for c in cases]


def counts(outcomes: list[Outcome]) -> dict[str, int]:
    """Cases, clear errors, works, tracebacks, hangs and other failures."""
    out = {"cases": len(outcomes), "clear errors": 0, "works": 0, "tracebacks": 0, "hangs": 0, "other failures": 0}
    for o in outcomes:
        key = {"clear error": "clear errors", "works": "works", "traceback": "tracebacks", "hang": "hangs"}.get(
            o.verdict, "other failures")
        out[key] += 1
    return out
