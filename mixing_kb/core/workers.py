"""A pool of worker processes (multiprocessing "spawn") running tasks, each within a time limit.

    >>> pool = WorkerPool(work, workers=2, max_queued=8, name="simulation-worker")
    >>> future = pool.submit((a, b), timeout_s=120, on_message=print)
    >>> future.result()                       # what work(a, b) returned in its worker, or what it raised

A task past its time limit has its worker killed and fails with TimedOut; a worker that ends in the
middle of a task (a signal, an exit, an abort at its memory limit) fails it with Died and the exit
status. Either way a fresh worker is started at once, and the other workers carry on; with
``spares``, that many extra workers are kept started and idle, so that the next task does not wait
for a new one to boot. ``niceness`` runs the workers' tasks below the parent's priority. Tasks wait in a
queue while every worker is busy; past max_queued, submit raises QueueFull. A task given a
``deadline`` counts its wait for a worker in it (but not the pool's very first start-up): one still
waiting at its deadline fails with TimedOut (``started`` false). Inside a task, report(message) reaches
the task's on_message in the parent.

A worker stays for the next task, unless tasks_per_worker says how many it runs before it retires. It
ignores Ctrl-C, which is the parent's to handle. Because of "spawn", work must be importable by name
and a program's main module must keep its start-up under ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, wait
from dataclasses import dataclass
from typing import Any

from .errors import MixingError

__all__ = ["WorkerPool", "QueueFull", "TimedOut", "Died", "report"]


class QueueFull(Exception):
    """As many tasks are waiting as the pool queues."""

    def __init__(self, limit: int) -> None:
        super().__init__(f"{limit} tasks are waiting already, as many as the pool queues.")
        self.limit = limit


class TimedOut(Exception):
    """The task ran past its time limit and its worker was killed, or it waited for a worker past its deadline."""

    def __init__(self, limit_s: float | None, *, started: bool = True, waited_s: float = 0.0) -> None:
        limit = f" of {limit_s:g} s" if limit_s is not None else ""
        if started:
            super().__init__(f"ran past its limit{limit}")
        else:
            super().__init__(f"waited {waited_s:.1f} s for a free worker, past its limit{limit}, and never ran")
        self.limit_s = limit_s
        self.started = started
        self.waited_s = waited_s


class Died(Exception):
    """The worker ended before it answered; exit_code is negative for a signal, None if unknown."""

    def __init__(self, exit_code: int | None) -> None:
        if exit_code is not None and exit_code < 0:
            super().__init__(f"was killed by signal {-exit_code}")
        else:
            super().__init__(f"exited with status {exit_code}")
        self.exit_code = exit_code


# ---- inside a worker process

_parent = None  # the worker's end of its pipe, once it runs tasks


def report(message: Any) -> None:
    """From inside a task: send message to the task's on_message in the parent."""
    if _parent is None:
        raise RuntimeError("report() works only inside a task of a WorkerPool.")
    _parent.send(("message", message))


def _main(
    conn, work: Callable, initializer: Callable | None, initargs: tuple, memory_limit_mb: int | None, niceness: int = 0
) -> None:
    """A worker's life: answer tasks from the parent until it closes the pipe."""
    global _parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if memory_limit_mb:
        try:
            import resource

            limit = memory_limit_mb * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        except (ImportError, ValueError, OSError):
            pass  # no address-space limit on this platform; the time limit still holds
    if initializer is not None:
        initializer(*initargs)
    if niceness:
        try:  # after start-up, which runs at full priority so that a replacement is soon ready
            os.nice(niceness)
        except (AttributeError, OSError):
            pass  # no priorities on this platform
    _parent = conn
    conn.send(("ready", None))
    while True:
        try:
            args = conn.recv()
        except EOFError:
            return
        try:
            reply = ("done", work(*args))
        except Exception as exc:  # the task's failure, for the parent to raise; the worker lives on
            reply = ("raised", _portable(exc))
        try:
            conn.send(reply)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:  # a result that does not pickle
            conn.send(("raised", RuntimeError(f"The task's result could not be sent: {exc}")))


def _portable(exc: Exception) -> Exception:
    """exc if it survives pickling both ways, else a RuntimeError saying what it was."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


# ---- in the parent


@dataclass
class _Task:
    args: tuple
    timeout_s: float | None
    deadline: float | None  # time.monotonic() by which the task must be done, its wait for a worker included
    submitted: float
    on_start: Callable[[int], Any] | None
    on_message: Callable[[Any], Any] | None
    future: Future

    def waited_out(self) -> TimedOut:
        return TimedOut(self.timeout_s, started=False, waited_s=time.monotonic() - self.submitted)


class _Worker:
    """One worker process and the parent's end of its pipe; driven by one thread at a time."""

    def __init__(self, pool: WorkerPool) -> None:
        self.conn, child = pool._context.Pipe()
        self.process = pool._context.Process(
            target=_main, args=(child, pool.work, pool.initializer, pool.initargs, pool.memory_limit_mb, pool.niceness),
            name=pool.name, daemon=True,
        )
        self.process.start()
        child.close()  # so that the worker's death reads as EOF here
        self.generation = pool._generation
        self.ready = False
        self.tasks = 0
        # the pool's close() and the worker's driving thread may both stop it, at the same moment
        self._stopping = threading.Lock()
        self._stopped = False

    def wait_ready(self, timeout_s: float) -> bool:
        if not self.ready:
            try:
                self.ready = self.conn.poll(timeout_s) and self.conn.recv()[0] == "ready"
            except (EOFError, OSError):
                pass
        return self.ready

    def exit_code(self) -> int | None:
        self.process.join(2)
        return self.process.exitcode

    def kill(self) -> None:
        """Send the worker SIGKILL, not waiting for its end (slow for a low-priority process on a busy machine)."""
        with self._stopping:
            if not self._stopped and self.process.is_alive():
                self.process.kill()

    def stop(self, *, kill: bool = True) -> None:
        """Kill the worker, or with kill=False let it finish by closing its pipe; wait for its end. Idempotent."""
        with self._stopping:
            if self._stopped:
                return
            self._stopped = True
            if not kill:
                self.conn.close()
                self.process.join(5)
            if self.process.is_alive():
                self.process.kill()
            self.process.join(5)
            self.conn.close()


def _reap(worker: _Worker) -> None:
    """Wait for a killed worker's end, for a moment here and then in the background: its task should not wait long."""
    worker.process.join(1.0)
    threading.Thread(target=worker.stop, name="worker-reaper", daemon=True).start()


def _stop_all(workers: set) -> None:
    for worker in list(workers):
        worker.stop()
    workers.clear()


class WorkerPool:
    """Up to `workers` processes running work(*args) for submitted tasks, started as tasks need them."""

    def __init__(
        self,
        work: Callable,
        *,
        workers: int = 1,
        max_queued: int | None = None,
        name: str = "worker",
        initializer: Callable | None = None,
        initargs: tuple = (),
        memory_limit_mb: int | None = None,
        tasks_per_worker: int | None = None,
        start_timeout_s: float = 60.0,
        spares: int = 0,
        niceness: int = 0,
    ) -> None:
        if workers < 1 or spares < 0:
            raise ValueError("A WorkerPool needs at least one worker, and spares cannot be negative.")
        self.work = work
        self.size = workers
        self.spares = spares
        self.niceness = niceness
        self.max_queued = max_queued
        self.name = name
        self.initializer = initializer
        self.initargs = tuple(initargs)
        self.memory_limit_mb = memory_limit_mb
        self.tasks_per_worker = tasks_per_worker
        self.start_timeout_s = start_timeout_s
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._all: set[_Worker] = set()
        self._idle: list[_Worker] = []  # the most recently used last: its caches are the warmest
        self._busy = 0  # tasks holding a worker: at most size, whatever the spares
        self._warm = False  # a worker has been ready once: from then on a start-up counts in a deadline
        self._queue: deque[_Task] = deque()
        self._threads: set[threading.Thread] = set()
        self._generation = 0  # bumped by close(): what an older generation holds is not handed on
        self._finalizer = weakref.finalize(self, _stop_all, self._all)

    def submit(
        self,
        args: tuple = (),
        *,
        timeout_s: float | None = None,
        deadline: float | None = None,
        on_start: Callable[[int], Any] | None = None,
        on_message: Callable[[Any], Any] | None = None,
    ) -> Future:
        """Run work(*args) in a worker; on_start gets the worker's pid as the task starts there.

        The future fails with TimedOut, Died, what work raised, or a MixingError if no worker started
        within start_timeout_s. timeout_s counts from the task's start, not from the worker's;
        deadline, a time.monotonic() value, bounds the wait for a worker and the run together.
        """
        if timeout_s is not None and not timeout_s > 0:
            raise ValueError("timeout_s must be positive.")
        task = _Task(tuple(args), timeout_s, deadline, time.monotonic(), on_start, on_message, Future())
        with self._lock:
            worker = self._take()
            if worker is not None:
                self._busy += 1
                self._drive_in_thread(worker, task)
                self._top_up()
            elif self.max_queued is not None and len(self._queue) >= self.max_queued:
                raise QueueFull(self.max_queued)
            else:
                self._queue.append(task)
        return task.future

    def run(
        self, args: tuple = (), *, timeout_s: float | None = None, deadline: float | None = None, **callbacks
    ) -> Any:
        """submit() and wait for the result; a task still waiting for a worker at its deadline leaves the queue."""
        future = self.submit(args, timeout_s=timeout_s, deadline=deadline, **callbacks)
        if deadline is not None and not wait([future], max(0.0, deadline - time.monotonic())).done:
            with self._lock:
                task = next((t for t in self._queue if t.future is future), None)
                if task is not None:
                    self._queue.remove(task)
            if task is not None:
                future.cancel()
                raise task.waited_out()
            # it started meanwhile: its driver holds it to the same deadline
        return future.result()

    @property
    def waiting(self) -> int:
        """How many tasks wait for a worker."""
        return len(self._queue)

    def close(self) -> None:
        """Kill every worker (their tasks fail with Died), cancel the waiting tasks, wait for the pool's threads.

        A later submit starts fresh workers.
        """
        with self._lock:
            self._generation += 1
            workers = list(self._all)
            self._all.clear()
            self._idle.clear()
            waiting = list(self._queue)
            self._queue.clear()
            self._busy = 0
            self._warm = False
            threads = [t for t in self._threads if t is not threading.current_thread()]
        for task in waiting:
            task.future.cancel()
        for worker in workers:
            worker.stop()
        for thread in threads:
            thread.join(10)

    # ---- inside, with the lock held

    def _take(self, *, busy: int | None = None) -> _Worker | None:
        """An idle worker (a booted one first), or a new one while there is room; None when all are busy."""
        if (self._busy if busy is None else busy) >= self.size:
            return None
        for worker in [w for w in self._idle if not w.process.is_alive()]:
            # died while idle (killed from outside): not the next task's fault
            self._idle.remove(worker)
            self._all.discard(worker)
            worker.stop()
        if self._idle:
            booted = [w for w in self._idle if w.wait_ready(0)]
            worker = (booted or self._idle)[-1]
            self._idle.remove(worker)
            return worker
        if len(self._all) < self.size + self.spares:
            worker = _Worker(self)
            self._all.add(worker)
            return worker
        return None

    def _top_up(self, *, replace: bool = False) -> None:
        """Start idle workers until spares are idle, or one for a lost worker (replace); within size + spares."""
        want = self.spares - (len(self._all) - self._busy)
        if replace:
            want = max(want, 1)
        for _ in range(min(want, self.size + self.spares - len(self._all))):
            try:
                worker = _Worker(self)
            except Exception:  # no process to be had now: the next task starts one or fails
                return
            self._all.add(worker)
            self._idle.insert(0, worker)  # taken last: the used ones have warm caches

    def _drive_in_thread(self, worker: _Worker, task: _Task) -> None:
        thread = threading.Thread(target=self._drive, args=(worker, task), name=f"{self.name}-driver", daemon=True)
        self._threads.add(thread)
        thread.start()

    # ---- the driving threads

    def _drive(self, first: _Worker, task: _Task | None) -> None:
        """Run task on first, then the queued tasks as long as there are some; then leave the worker idle."""
        generation = first.generation
        worker: _Worker | None = first
        try:
            while task is not None:
                assert worker is not None  # a task is kept below only with a worker to run it
                keep, replace, failure = self._execute(worker, task)
                failed = task.future
                dead: _Worker | None = None
                if keep and self.tasks_per_worker is not None and worker.tasks >= self.tasks_per_worker:
                    keep = False  # retired: the next task gets a new one
                    worker.stop(kill=False)
                elif not keep:
                    dead = worker
                    dead.kill()  # its end is waited for a moment, then in a thread of its own
                lost: tuple[_Task, Exception] | None = None
                with self._lock:
                    if not keep:
                        self._all.discard(worker)
                        worker = None
                    if self._generation != generation:
                        if failure is not None:
                            failed.set_exception(failure)
                        if dead is not None:
                            threading.Thread(target=dead.stop, daemon=True).start()  # not under the lock
                        return  # closed meanwhile: the workers and the queue are not this thread's any more
                    task = self._queue.popleft() if self._queue else None
                    if worker is None and task is not None:
                        try:
                            worker = self._take(busy=self._busy - 1)  # this thread's own place counts as free
                        except Exception as exc:  # no process to be had: the task fails, not the pool
                            lost = (task, exc)
                            task = None
                        if worker is None and task is not None:
                            self._queue.appendleft(task)  # no room after all; the next free worker runs it
                            task = None
                    if task is None:
                        if worker is not None:
                            self._idle.append(worker)
                        self._busy -= 1
                    # started now, so that the next task does not wait for it to boot
                    self._top_up(replace=replace)
                # reported once the replacement is started, so whoever sees the failure finds the pool whole
                if dead is not None:
                    _reap(dead)
                if failure is not None:
                    failed.set_exception(failure)
                if lost is not None:
                    lost[0].future.set_exception(lost[1])
        finally:
            with self._lock:
                self._threads.discard(threading.current_thread())

    def _execute(self, worker: _Worker, task: _Task) -> tuple[bool, bool, BaseException | None]:
        """Run one task; (whether the worker can take another, whether a dead one is to be replaced, the
        failure to report once it is replaced)."""
        future = task.future
        if not future.set_running_or_notify_cancel():
            return True, False, None
        asked = time.monotonic()
        if task.deadline is not None and asked >= task.deadline:
            future.set_exception(task.waited_out())
            return True, False, None
        warm = self._warm
        boot_s = self.start_timeout_s
        if warm and task.deadline is not None:
            boot_s = min(boot_s, task.deadline - asked)
        if not worker.wait_ready(boot_s):
            if worker.process.exitcode is not None or time.monotonic() - asked < boot_s:
                return False, True, Died(worker.exit_code())  # its pipe closed early: killed or failed while booting
            if boot_s < self.start_timeout_s:
                future.set_exception(task.waited_out())  # still starting: it serves a later task
                return True, False, None
            future.set_exception(MixingError(
                f"The {self.name} process did not start within {self.start_timeout_s:g} s (exit code "
                f"{worker.process.exitcode}); a main module that does work on import needs an "
                "if __name__ == '__main__' guard."
            ))
            return False, False, None
        try:
            if task.on_start is not None:
                pid = worker.process.pid
                assert pid is not None  # wait_ready saw the process started
                task.on_start(pid)
            worker.conn.send(task.args)
        except (EOFError, OSError):
            return False, True, Died(worker.exit_code())
        except Exception as exc:  # args that do not pickle, or on_start failing: the worker never saw the task
            future.set_exception(exc)
            return True, False, None
        worker.tasks += 1
        deadline = None if task.timeout_s is None else time.monotonic() + task.timeout_s
        self._warm = True
        if task.deadline is not None:  # the pool's first start-up is not the task's time: the deadline moves by it
            moved = task.deadline + (0.0 if warm else time.monotonic() - asked)
            deadline = moved if deadline is None else min(deadline, moved)
        try:
            while True:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    worker.kill()
                    return False, True, TimedOut(task.timeout_s)
                if not worker.conn.poll(left):
                    continue
                kind, value = worker.conn.recv()
                if kind == "message":
                    if task.on_message is not None:
                        task.on_message(value)
                    continue
                if kind == "done":
                    future.set_result(value)
                else:
                    future.set_exception(value)
                return True, False, None
        except (EOFError, OSError):
            return False, True, Died(worker.exit_code())
        except Exception as exc:  # on_message failed, or a reply did not unpickle: the task's stream is lost
            worker.stop()
            return False, True, exc
