"""A Ctrl-C while a worker process sends its result: the process still ends (issue 24).

``shared_map`` stops its worker processes at once on an interrupt.  A worker stopped
in the middle of sending a result left half a message in the result pipe; the pool's
manager thread waited for the rest for ever, and the interpreter, which joins that
thread at exit, with it: the command never ended after its line (seen once in a
whole-suite run under load).  The script below makes the window wide (a 400 MB
result) and interrupts this process at several times into the send; every run must
end at once.  Before the fix the runs from about 0.6 s hung until killed.
"""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

SCRIPT = '''
import os, time
from pathlib import Path
from eavesguard.models.base.executors import shared_map

MARK = Path(os.environ["MARK"])

def task(i):
    if os.getpid() == int(os.environ["MAIN_PID"]):  # this process's own tasks
        if not MARK.exists():
            time.sleep(0.05)
            return None
        time.sleep(float(os.environ["DELAY"]))  # into the worker's send
        raise KeyboardInterrupt
    import numpy as np
    big = np.ones(50_000_000)  # 400 MB: pickled and sent for about a second
    MARK.touch()
    return big

if __name__ == "__main__":
    os.environ["MAIN_PID"] = str(os.getpid())
    try:
        shared_map(task, list(range(400)), 2)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
'''


@pytest.mark.parametrize("delay", [0.3, 0.6, 0.9, 1.2])
def test_an_interrupt_during_a_workers_send_still_ends_the_process(tmp_path, delay):
    script = tmp_path / "interrupt_during_send.py"
    script.write_text(SCRIPT, encoding="utf-8")
    env = {**os.environ, "MARK": str(tmp_path / "sending"), "DELAY": str(delay)}
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=env, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "interrupted"
    assert (tmp_path / "sending").exists()  # the worker had started to send
