"""The worker-process pool in real spawned processes: results, errors, limits, deaths, the bounded queue."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from mixing_kb.core.errors import QueryError
from mixing_kb.core.workers import Died, QueueFull, TimedOut, WorkerPool, report
from probes import HANG_S, wait_until

# ---- tasks, run in the workers (importable by name, as "spawn" needs)


def _echo(value):
    return value, os.getpid()


def _fail(message):
    raise QueryError(message, line=3, column=7)


def _wait_for(path, value=None):
    """Block until path exists (the test's signal to go on)."""
    wait_until(Path(path).exists, f"{path} appearing")
    return value


def _exit(code):
    os._exit(code)


def _kill_self():
    os.kill(os.getpid(), signal.SIGKILL)


def _progress(steps):
    for i in range(steps):
        report(("step", i))
    return "done"


def _allocate(megabytes):
    return len(bytearray(megabytes * 1024 * 1024))


def _unpicklable():
    return threading.Lock()


def _init(value):
    global _initialized
    _initialized = value


def _initialized_value():
    return _initialized


@pytest.fixture
def pools():
    made: list[WorkerPool] = []

    def make(work, **options) -> WorkerPool:
        pool = WorkerPool(work, name="test-worker", **options)
        made.append(pool)
        return pool

    yield make
    for pool in made:
        pool.close()


def _alive_workers() -> list:
    return [p for p in multiprocessing.active_children() if p.name == "test-worker"]


# ---- answers


def test_a_task_runs_in_another_process_and_a_warm_worker_takes_the_next(pools):
    pool = pools(_echo)
    value, pid = pool.run(("hello",), timeout_s=30)
    assert value == "hello" and pid != os.getpid()
    assert pool.run(("again",), timeout_s=30) == ("again", pid)


def test_an_error_comes_back_whole_with_its_fields_and_the_worker_lives_on(pools):
    pool = pools(_fail)
    with pytest.raises(QueryError) as info:
        pool.run(("does not parse",), timeout_s=30)
    assert info.value.message == "does not parse" and info.value.fields == {"line": 3, "column": 7}
    assert info.value.to_dict()["error"]["code"] == "invalid_query"
    assert len(_alive_workers()) == 1


def test_a_result_that_does_not_pickle_is_an_error_not_a_hang(pools):
    with pytest.raises(RuntimeError, match="could not be sent"):
        pools(_unpicklable).run((), timeout_s=30)


def test_the_initializer_runs_in_each_worker_before_its_tasks(pools):
    assert pools(_initialized_value, initializer=_init, initargs=("ready",)).run(timeout_s=30) == "ready"


def test_messages_reach_on_message_in_order_before_the_result(pools):
    seen: list = []
    started: list[int] = []
    future = pools(_progress).submit((4,), timeout_s=30, on_start=started.append, on_message=seen.append)
    assert future.result(60) == "done"
    assert seen == [("step", i) for i in range(4)]
    assert len(started) == 1 and started[0] != os.getpid()


def test_report_outside_a_worker_is_refused():
    with pytest.raises(RuntimeError):
        report("nobody listens")


# ---- limits and deaths


def test_a_task_past_its_time_limit_is_killed_and_a_fresh_worker_answers_next(pools, tmp_path):
    pool = pools(_wait_for)
    with pytest.raises(TimedOut) as info:
        pool.run((str(tmp_path / "never"),), timeout_s=0.5)
    assert info.value.limit_s == 0.5
    assert pool.run((str(tmp_path), "next"), timeout_s=30) == "next"  # tmp_path exists: no wait
    wait_until(lambda: len(_alive_workers()) == 1, "the killed worker being reaped, one worker left")


def test_a_worker_that_exits_or_is_killed_is_reported_with_its_status(pools):
    with pytest.raises(Died) as exited:
        pools(_exit).run((3,), timeout_s=30)
    assert exited.value.exit_code == 3 and str(exited.value) == "exited with status 3"
    with pytest.raises(Died) as killed:
        pools(_kill_self).run((), timeout_s=30)
    assert killed.value.exit_code == -signal.SIGKILL and str(killed.value) == "was killed by signal 9"


def test_a_worker_killed_while_idle_is_replaced_without_failing_the_next_task(pools):
    pool = pools(_echo)
    _, pid = pool.run((1,), timeout_s=30)
    os.kill(pid, signal.SIGKILL)
    wait_until(lambda: all(p.pid != pid for p in _alive_workers()), "the killed worker being reaped")
    value, new_pid = pool.run((2,), timeout_s=30)
    assert value == 2 and new_pid != pid


def test_the_memory_limit_holds_in_the_worker(pools):
    pool = pools(_allocate, memory_limit_mb=1024)
    with pytest.raises(MemoryError):
        pool.run((2048,), timeout_s=30)
    assert pool.run((1,), timeout_s=30) == 1024 * 1024


def test_tasks_per_worker_gives_each_task_a_process_of_its_own(pools):
    pool = pools(_echo, tasks_per_worker=1)
    pids = {pool.run((i,), timeout_s=30)[1] for i in range(3)}
    assert len(pids) == 3


# ---- the queue


def test_a_busy_worker_holds_up_only_its_own_task(pools, tmp_path):
    pool = pools(_wait_for, workers=2)
    slow = pool.submit((str(tmp_path / "go"), "slow"), timeout_s=60)
    assert pool.run((str(tmp_path), "fast"), timeout_s=30) == "fast"
    assert not slow.done()
    (tmp_path / "go").touch()
    assert slow.result(60) == "slow"


def test_past_max_queued_submit_raises_queue_full_and_the_queue_then_runs(pools, tmp_path):
    pool = pools(_wait_for, workers=1, max_queued=1)
    go = tmp_path / "go"
    running = pool.submit((str(go), 1), timeout_s=60)
    waiting = pool.submit((str(go), 2), timeout_s=60)
    assert pool.waiting == 1
    with pytest.raises(QueueFull) as info:
        pool.submit((str(go), 3), timeout_s=60)
    assert info.value.limit == 1
    go.touch()
    assert running.result(60) == 1 and waiting.result(60) == 2
    assert pool.run((str(go), 4), timeout_s=30) == 4


def test_close_fails_the_running_task_cancels_the_waiting_and_a_later_submit_starts_afresh(pools, tmp_path):
    pool = pools(_wait_for, workers=1)
    started = threading.Event()
    running = pool.submit((str(tmp_path / "never"),), timeout_s=60, on_start=lambda pid: started.set())
    waiting = pool.submit((str(tmp_path / "never"),), timeout_s=60)
    assert started.wait(60)
    pool.close()
    assert waiting.cancelled()
    with pytest.raises(Died):
        running.result(10)
    assert not _alive_workers()
    assert pool.run((str(tmp_path), "after"), timeout_s=30) == "after"


# ---- deadlines and spares


def test_a_task_still_waiting_at_its_deadline_fails_at_once_and_leaves_the_queue(pools, tmp_path):
    pool = pools(_wait_for, workers=1)
    started = threading.Event()
    busy = pool.submit((str(tmp_path / "go"), "busy"), timeout_s=HANG_S, on_start=lambda pid: started.set())
    assert started.wait(HANG_S)
    with pytest.raises(TimedOut) as info:
        pool.run((str(tmp_path), "late"), timeout_s=30, deadline=time.monotonic() + 0.2)
    assert info.value.started is False and "never ran" in str(info.value)
    assert not busy.done() and pool.waiting == 0  # answered while the only worker was still busy
    (tmp_path / "go").touch()
    assert busy.result(HANG_S) == "busy"
    assert pool.run((str(tmp_path), "next"), timeout_s=30, deadline=time.monotonic() + HANG_S) == "next"


def test_a_deadline_bounds_the_run_as_well(pools, tmp_path):
    pool = pools(_wait_for)
    assert pool.run((str(tmp_path), "booted"), timeout_s=30) == "booted"
    with pytest.raises(TimedOut) as info:
        pool.run((str(tmp_path / "never"),), deadline=time.monotonic() + 0.5)
    assert info.value.started is True


def test_a_spare_worker_started_before_a_kill_takes_the_next_task(pools, tmp_path):
    pool = pools(_wait_for, workers=1, spares=1)
    assert pool.run((str(tmp_path), "first"), timeout_s=30) == "first"
    wait_until(lambda: len(_alive_workers()) == 2, "the spare worker starting")
    before = {p.pid for p in _alive_workers()}
    runaway: list[int] = []
    with pytest.raises(TimedOut):
        pool.run((str(tmp_path / "never"),), timeout_s=0.5, on_start=runaway.append)
    nxt: list[int] = []
    assert pool.run((str(tmp_path), "next"), timeout_s=30, on_start=nxt.append) == "next"
    assert nxt[0] in before and nxt[0] != runaway[0]  # a process started before the kill, not a new one
    wait_until(lambda: len(_alive_workers()) == 2 and runaway[0] not in {p.pid for p in _alive_workers()},
               "a new spare replacing the killed worker")


def test_spares_never_run_more_tasks_at_once_than_workers(pools, tmp_path):
    pool = pools(_wait_for, workers=1, spares=2)
    started = threading.Event()
    first = pool.submit((str(tmp_path / "go"), 1), timeout_s=HANG_S, on_start=lambda pid: started.set())
    assert started.wait(HANG_S)
    second = pool.submit((str(tmp_path / "go"), 2), timeout_s=HANG_S)
    assert pool.waiting == 1 and not second.running()
    (tmp_path / "go").touch()
    assert first.result(HANG_S) == 1 and second.result(HANG_S) == 2
