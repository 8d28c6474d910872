"""Hostile files and signals: Ctrl-C early, a stalled named pipe, report folders.

Real processes, real signals, real FIFOs and real folders: a Ctrl-C while
the command is still importing ends in one line and exit 130; a pipe whose
writer stalls times out after the guard; ``--out`` never deletes a file the
user put in an earlier report, never leaves a stray symbolic link, and
refuses the current folder before any work.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.system import spec as specfile
from eavesguard.models.system.spec import load_spec, paper_example_path

from conftest import assert_one_line_error, run_cli

EXE = Path(sys.executable).with_name("eavesguard")
PAPER = paper_example_path().read_bytes()
GRID = ("--gamma-bar", "0.3:0.6:3", "--gamma-e", "0.2:0.4:3")


# --- Ctrl-C in the first half second ------------------------------------------

def _importing_numpy(pid: int) -> bool:
    """Whether the process has mapped numpy's C core (it is inside the heavy imports)."""
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children, their children, ...), from /proc."""
    found, todo = [], [pid]
    while todo:
        try:
            kids = Path(f"/proc/{todo.pop()}/task").glob("*/children")
            new = [int(c) for f in kids for c in f.read_text().split()]
        except OSError:
            new = []
        found += new
        todo += new
    return found


def _ignores_sigint(pid: int) -> bool:
    """Whether ``pid`` has SIGINT ignored (bit 2 of SigIgn in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True  # gone: it cannot print anything
    mask = next(ln for ln in status.splitlines() if ln.startswith("SigIgn:")).split()[1]
    return bool(int(mask, 16) & (1 << (signal.SIGINT - 1)))


def _workers_ready(pid: int) -> bool:
    """The pool is up: at least two helper processes, every one leaving Ctrl-C to the parent
    (a worker still starting would be Python's to interrupt, with a traceback)."""
    kids = _descendants(pid)
    return len(kids) >= 2 and all(_ignores_sigint(k) for k in kids)


def _interrupt(argv, *, when, group=False):
    proc = subprocess.Popen([str(EXE), *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=group)
    start = time.monotonic()
    while not when(proc, time.monotonic() - start) and time.monotonic() - start < 60:
        time.sleep(0.002)
    (os.killpg if group else os.kill)(proc.pid, signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    return proc.returncode, err


@pytest.mark.parametrize("argv", [("analyse",), ("design",), ("simulate",), ("threshold",),
                                  ("report", "--out", "{tmp}/r"), ("study", *GRID)])
def test_ctrl_c_during_the_imports_is_one_line_and_130(tmp_path, argv):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, err = _interrupt(argv, when=lambda p, t: _importing_numpy(p.pid))
    assert (code, err) == (130, "eavesguard: interrupted\n")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("delay", [0.1, 0.25, 0.5])
def test_ctrl_c_at_fixed_times_in_the_first_half_second(delay):
    """At ``delay`` s, or once the interpreter has started if that is later: before the
    launcher runs eavesguard code (Python's own start-up and ``site``, about 0.1 s here)
    a Ctrl-C is Python's to handle, and no package code can change that."""
    code, err = _interrupt(["design"], when=lambda p, t: t >= delay and _importing_numpy(p.pid))
    assert (code, err) == (130, "eavesguard: interrupted\n")


_SWALLOWED = """
import time
from eavesguard.reports import cli
cli._python_sigint()
class Swallows:
    def __del__(self):
        raise KeyboardInterrupt  # where Python ignores errors, as in an import lock callback
try:
    Swallows()
    for _ in range(200):
        time.sleep(0.01)
    print("went on")
except KeyboardInterrupt:
    print("interrupted")
"""


def test_an_interrupt_swallowed_in_a_callback_is_raised_again():
    """Measured: under load about 1 in 15 Ctrl-Cs at 0.5 s landed in an import lock's
    weakref callback, was printed as 'Exception ignored' and the command went on."""
    out = subprocess.run([sys.executable, "-c", _SWALLOWED], capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.strip() == "interrupted" and out.stderr == ""


_HALF_BUILT = """
import sys
from eavesguard.reports import cli
cli._python_sigint()
class HalfBuilt:  # as a Dask Future whose __init__ a Ctrl-C cut short
    def __del__(self):
        self._cleared
HalfBuilt()
print("before", flush=True)
cli._INTERRUPTS[0] = int(sys.argv[1])  # a Ctrl-C counted (1) or none (0)
HalfBuilt()
print("after", flush=True)
"""


@pytest.mark.parametrize("interrupted", [0, 1])
def test_finalizer_errors_after_a_ctrl_c_print_nothing(interrupted):
    """After the interrupt's line, an object the interrupt left half-built may fail in its
    finalizer ('Exception ignored in: Future.__del__ ... no attribute _cleared', seen once
    after a Ctrl-C to 'attack --workers 2'): nothing more is printed then.  Without an
    interrupt such an error is still shown, as Python shows it."""
    out = subprocess.run([sys.executable, "-c", _HALF_BUILT, str(interrupted)],
                         capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["before", "after"]
    shown = out.stderr.count("AttributeError")
    assert shown == (1 if interrupted else 2), out.stderr


@pytest.mark.parametrize("then", [None, ImportError("initialization failed")])
def test_an_interrupt_a_library_swallows_still_ends_the_command(monkeypatch, capsys, then):
    """Swallowed, or turned into another error (measured: 'ImportError: initialization
    failed' when it lands in an extension module's start-up): still one line and 130."""
    from eavesguard.reports import cli
    from eavesguard.reports.cli.commands import analyse as cmd_analyse

    def swallowing_command(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
        except KeyboardInterrupt:  # a library that catches it and carries on
            pass
        if then is not None:
            raise then
        return 0

    monkeypatch.setattr(cmd_analyse, "run", swallowing_command)
    previous = signal.getsignal(signal.SIGINT)
    try:
        code = cli.main(["analyse"])
    finally:
        signal.signal(signal.SIGINT, previous)
    assert code == 130 and capsys.readouterr().err == "eavesguard: interrupted\n"


def test_ctrl_c_to_the_process_group_stops_worker_processes_quietly():
    """As a terminal sends it: to the parent and its worker processes, which print nothing."""
    argv = ["simulate", "--paths", "300000", "--processes", "2", "--no-progress"]
    code, err = _interrupt(argv, when=lambda p, t: t >= 3.0 and _workers_ready(p.pid),
                           group=True)
    assert (code, err) == (130, "eavesguard: interrupted\n")


# --- a named pipe whose writer sends part of a spec and stays open -------------

def _writer(fifo: Path, data: bytes, hold: float, close: bool = True) -> threading.Thread:
    def run():
        deadline = time.monotonic() + 30
        while True:  # wait for the reader without blocking forever
            try:
                fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
                break
            except OSError:
                if time.monotonic() > deadline:
                    return
                time.sleep(0.01)
        os.set_blocking(fd, True)
        os.write(fd, data)
        time.sleep(hold)
        os.close(fd)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_a_stalled_pipe_times_out_with_one_error(tmp_path, monkeypatch):
    monkeypatch.setattr(specfile, "FIFO_WAIT_SECONDS", 0.5)  # the guard, shortened
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    _writer(fifo, PAPER[:200], hold=3.0)
    start = time.monotonic()
    with pytest.raises(SpecError, match=r"named pipe and its writer sent 200 bytes but did not "
                                        r"close it within 0.5 s; write the whole spec"):
        load_spec(fifo)
    assert time.monotonic() - start < 2.0


def test_a_pipe_with_the_whole_spec_is_read(tmp_path, monkeypatch):
    monkeypatch.setattr(specfile, "FIFO_WAIT_SECONDS", 5.0)
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    _writer(fifo, PAPER, hold=0.2)  # sent at once, closed a little later
    assert load_spec(fifo).raw == load_spec(None).raw


def test_the_default_guard_ends_a_stalled_pipe_after_10_s(tmp_path):
    """The real command, the default 10 s guard, a writer that stays open for 30 s."""
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    _writer(fifo, PAPER[:200], hold=30.0)
    start = time.monotonic()
    res = subprocess.run([str(EXE), "analyse", str(fifo)], capture_output=True, text=True,
                         timeout=60)
    took = time.monotonic() - start
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "did not close it within 10 s" in res.stderr
    assert 10.0 <= took < 20.0


# --- report folders ---------------------------------------------------------

def _study(capsys, out, *more):
    return run_cli(capsys, "study", *GRID, "--out", str(out), *more)


@pytest.fixture
def earlier(tmp_path, capsys):
    out = tmp_path / "rep"
    code, _, err = _study(capsys, out)
    assert code == 0, err
    return out


def test_a_user_file_in_an_earlier_report_is_kept_and_the_command_refuses(earlier, capsys):
    (earlier / "notes.txt").write_text("my notes")
    (earlier / "figures" / "mine.png").write_bytes(b"not ours")
    before = {p: p.read_bytes() for p in earlier.rglob("*") if p.is_file()}
    code, _, err = _study(capsys, earlier)
    assert_one_line_error(code, err, "is an earlier eavesguard report that also holds files "
                                     "it did not write (figures/mine.png, notes.txt); "
                                     "replacing the report would delete them")
    assert {p: p.read_bytes() for p in earlier.rglob("*") if p.is_file()} == before
    # without the user's files the earlier report is replaced as before
    (earlier / "notes.txt").unlink()
    (earlier / "figures" / "mine.png").unlink()
    code, _, err = _study(capsys, earlier)
    assert code == 0, err
    data = json.loads((earlier / "data.json").read_text())
    assert sorted(data["eavesguard_files"]) == sorted(
        p.relative_to(earlier).as_posix() for p in earlier.rglob("*") if p.is_file())


def test_refusal_comes_before_the_work(earlier, tmp_path, monkeypatch):
    from eavesguard.reports.render.folder import write_folder

    calls = []
    (earlier / "notes.txt").write_text("x")
    with pytest.raises(SpecError, match="notes.txt"):
        write_folder(earlier, lambda tmp: calls.append(tmp) or [])
    inner = earlier / "figures"
    monkeypatch.chdir(earlier)
    for out in (".", str(earlier), "..", str(inner.parent)):
        with pytest.raises(SpecError, match="is the current folder or one of its parents"):
            write_folder(out, lambda tmp: calls.append(tmp) or [])
    assert calls == [] and sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_out_dot_inside_a_report_folder_is_a_clear_error(earlier, capsys, monkeypatch):
    monkeypatch.chdir(earlier)
    code, _, err = _study(capsys, ".")
    assert_one_line_error(code, err, "--out . is the current folder or one of its parents, "
                                     "which a report cannot replace while you stand in it")
    assert "Errno" not in err and (earlier / "data.json").is_file()


def test_a_symlink_out_is_followed_and_no_stray_link_is_left(earlier, tmp_path, capsys):
    link = tmp_path / "latest"
    link.symlink_to(earlier, target_is_directory=True)
    old = (earlier / "data.json").read_text()
    code, _, err = _study(capsys, link, "--gamma-e", "0.2:0.4:4")  # another grid
    assert code == 0, err
    assert link.is_symlink() and link.resolve() == earlier.resolve()
    new = (earlier / "data.json").read_text()
    assert new != old and json.loads(new)["study"]["gamma_e"] == [0.2, 0.2 + 0.2 / 3,
                                                                   0.2 + 0.4 / 3, 0.4]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["latest", "rep"]  # nothing stray
