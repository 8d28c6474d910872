"""Real signals to real processes: every interrupt ends the same way (issue 24).

* a second Ctrl-C while the first one's clean-up runs (``report``, ``transient
  --out``, ``design --transient``, ``attack --workers 2``) ended with status -2
  and no line: now 130 and ``eavesguard: interrupted``, and no folder is left;
* a Ctrl-C to the whole process group (a terminal's) during ``attack`` or
  ``study --workers 2`` printed Dask worker tracebacks after the line: now
  the one line only (the workers start with SIGINT blocked);
* a process started with SIGINT ignored had that choice overridden: now the
  command runs to its end.

Each process runs in its own session, so the signals reach only it (and, for
the group, its workers).  The signals are sent once the command has shown
its progress bar (the work has started), or after a pause for commands
without one; an early signal ends the same way (130 and the line).
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

EXE = Path(sys.executable).with_name("eavesguard")
LINE = "eavesguard: interrupted"


def _run(argv, *, signals, group=False, wait_for_stderr=False, pause=6.0, ignore=False,
         cwd=None, timeout=240):
    """Start ``eavesguard argv``, send ``signals`` SIGINTs 50 ms apart; (status, stderr)."""
    def preexec():
        if ignore:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([str(EXE), *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=preexec, cwd=cwd)
    chunks, first = [], threading.Event()

    def read():
        for chunk in iter(lambda: proc.stderr.read1(4096), b""):
            chunks.append(chunk)
            first.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        if wait_for_stderr:
            first.wait(timeout)
        else:
            time.sleep(pause)
        for _ in range(signals):
            if proc.poll() is not None:
                break
            if group:
                os.killpg(proc.pid, signal.SIGINT)
            else:
                proc.send_signal(signal.SIGINT)
            time.sleep(0.05)
        proc.wait(timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    reader.join(5)
    text = b"".join(chunks).decode(errors="replace")
    # every line holding "eavesguard:" (a progress bar redraws with carriage returns; the
    # interrupt's line must start a line of its own, not follow a bar)
    lines = [ln for ln in text.replace("\r", "\n").splitlines() if "eavesguard:" in ln]
    return proc.returncode, text, lines


def _ends_interrupted(code, text, lines):
    assert code == 130, text
    assert LINE in text, text
    assert "Traceback" not in text and "Error" not in text, text
    assert lines == [LINE], text


@pytest.mark.parametrize("label, argv, wait", [
    ("report", ("report", "--out", "{tmp}/r", "--progress"), True),
    ("transient --out", ("transient", "{long}", "--h", "0.5", "--out", "{tmp}/t"), False),
    ("design --transient", ("design", "--transient", "{long}"), False),
    ("attack --workers 2", ("attack", "--workers", "2", "--paths", "400000", "--steps", "1000",
                            "--burn-in", "10", "--noise", "paper", "--eavesdroppers", "naive",
                            "--progress"), True),
])
def test_a_second_ctrl_c_still_ends_with_the_line_and_130(tmp_path, tmp_path_factory, label,
                                                          argv, wait):
    import re

    from eavesguard.models.system.spec import paper_example_path

    long = tmp_path_factory.mktemp("spec") / "long.toml"  # 40,000 steps: still running at 6 s
    long.write_text(re.sub(r"(?m)^horizon = .*$", "horizon = 40000",
                           paper_example_path().read_text()), encoding="utf-8")
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{long}", str(long)) for a in argv]
    code, text, lines = _run(argv, signals=2, wait_for_stderr=wait, cwd=tmp_path)
    _ends_interrupted(code, text, lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no folder, no temporary one


@pytest.mark.parametrize("argv", [
    ("attack", "--workers", "2", "--paths", "400000", "--steps", "1000", "--burn-in", "10",
     "--noise", "paper", "--eavesdroppers", "naive,oracle", "--progress"),
    ("study", "--workers", "2", "--gamma-bar", "0.3:0.9:600", "--gamma-e", "0.1:0.9:600",
     "--progress"),
], ids=["attack", "study"])
def test_ctrl_c_to_the_process_group_prints_no_dask_worker_tracebacks(tmp_path, argv):
    code, text, lines = _run(argv, signals=1, group=True, wait_for_stderr=True, cwd=tmp_path)
    _ends_interrupted(code, text, lines)
    assert "Dask Worker" not in text and "Status.init" not in text and "nanny" not in text


def test_sigint_ignored_at_the_start_stays_ignored(tmp_path):
    """nohup-style: the caller ignored SIGINT, so the command runs to its normal end."""
    code, text, lines = _run(("transient", "--h", "0.5", "--json"), signals=2, pause=3.0,
                             ignore=True, cwd=tmp_path)
    assert code == 0, text
    assert LINE not in text


def _spawned_workers(pid: int) -> int:
    """How many of ``pid``'s descendants are multiprocessing spawns (Dask's nannies' workers)."""
    count, todo = 0, [pid]
    while todo:
        parent = todo.pop()
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
                cmd = (d / "cmdline").read_bytes()
            except (OSError, ValueError, IndexError):
                continue
            if ppid == parent:
                todo.append(int(d.name))
                count += b"spawn_main" in cmd
    return count


@pytest.mark.parametrize("after_spawn", [None, 0.0, 0.2, 0.5, 1.0, 2.0])
@pytest.mark.parametrize("argv", [
    ("attack", "--workers", "2", "--paths", "400000", "--steps", "1000", "--burn-in", "10",
     "--noise", "paper", "--eavesdroppers", "naive"),
    ("study", "--workers", "2", "--gamma-bar", "0.3:0.9:600", "--gamma-e", "0.1:0.9:600"),
], ids=["attack", "study"])
def test_ctrl_c_to_the_group_during_worker_start_up_is_one_line(argv, after_spawn):
    """A terminal's Ctrl-C while Dask's worker processes start (issue 24): at 1 s (the
    imports, before any worker), or ``after_spawn`` s after the first worker process
    appears (Python's start-up and imports in the workers, before their preload ignores
    SIGINT; about 2 s there under load).  Only the command's line, and status 130."""
    proc = subprocess.Popen([str(EXE), *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        start = time.monotonic()
        if after_spawn is None:
            time.sleep(1.0)
        else:
            while _spawned_workers(proc.pid) == 0 and time.monotonic() - start < 60:
                time.sleep(0.005)
            time.sleep(after_spawn)
        assert proc.poll() is None, "the command ended before the signal"
        os.killpg(proc.pid, signal.SIGINT)
        err = proc.communicate(timeout=120)[1].decode(errors="replace")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert (proc.returncode, err) == (130, LINE + "\n")
