"""elastic_map: the compiled Monte Carlo's threads, joining while the run already works.

The threads the default ``simulate`` uses are decided by measuring the idle CPUs for
50 ms on a helper thread while this thread runs the first chunks
(models.base.executors.elastic_map); these tests pin its contract with real threads.
"""

from __future__ import annotations

import threading
import time

import pytest

from eavesguard.models.base.executors import elastic_map


def test_results_in_task_order_and_every_task_reported_once():
    seen, ran_on = [], set()

    def fn(x):
        ran_on.add(threading.get_ident())
        time.sleep(0.002)  # long enough for the helper to join
        return x * x

    out, threads = elastic_map(fn, list(range(60)), lambda: 1, done=seen.append)
    assert out == [x * x for x in range(60)]
    assert sorted(seen) == list(range(60))
    assert threads == 2 and len(ran_on) == 2  # the helper took some of the tasks


def test_no_helper_keeps_the_calling_thread_alone():
    ran_on = set()
    out, threads = elastic_map(lambda x: ran_on.add(threading.get_ident()) or x, [1, 2, 3],
                               lambda: 0)
    assert (out, threads) == ([1, 2, 3], 1)
    assert ran_on == {threading.get_ident()}


def test_a_late_helper_takes_fewer_tasks():
    owner = {}

    def late():
        time.sleep(0.05)  # as the idle-CPU measurement does
        return 1

    def fn(i):
        owner[i] = threading.get_ident()
        time.sleep(0.005)
        return i

    elastic_map(fn, list(range(40)), late)
    mine = sum(1 for t in owner.values() if t == threading.get_ident())
    assert mine > 40 - mine  # this thread started first and took the first tasks
    assert owner[0] == threading.get_ident()


def test_an_error_stops_the_other_threads_taking_tasks_and_is_raised_here():
    started = []

    def fn(i):
        started.append(i)
        time.sleep(0.002)
        if i == 3:
            raise ValueError("chunk 3 failed")
        return i

    with pytest.raises(ValueError, match="chunk 3 failed"):
        elastic_map(fn, list(range(500)), lambda: 1)
    assert len(started) < 20  # the rest were never started


def test_an_interrupt_on_the_calling_thread_is_raised_once_the_helpers_stop():
    mine = []

    def fn(i):
        if threading.current_thread() is threading.main_thread():
            mine.append(i)
            if len(mine) == 3:  # the third task of this thread, whichever it is
                raise KeyboardInterrupt
        time.sleep(0.002)
        return i

    before = threading.active_count()  # other tests may leave threads of their own
    with pytest.raises(KeyboardInterrupt):
        elastic_map(fn, list(range(200)), lambda: 1)
    assert threading.active_count() <= before  # the helper finished before the raise
