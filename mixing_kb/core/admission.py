"""Admission control: how many expensive jobs of a kind run and wait in this process, and for how long.

    >>> sparql = Admission("sparql", running=2, waiting=2, wait_s=5.0)
    >>> with sparql.admit() as waited_s:     # BusyError at once when the queue is full, or after wait_s
    ...     pass

A job takes a slot of its own kind and, when the admission was made ``within`` a shared budget, a
slot of that budget too. The budget slot is taken first and never waited for: a job waiting for its
kind holds a request thread as much as a running one, so the budget counts both, and all expensive
kinds together never hold every request thread; cheap requests always find one free. Waiting is
first come, first served, and bounded by a deadline; past it, or with the queue full, the job is
refused with BusyError (503, ``retry_after_s``) at once. ``running=None`` sets no limit at all.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import BusyError

__all__ = ["Admission"]


class Admission:
    """At most ``running`` jobs of one kind at once and ``waiting`` more queued, each for at most ``wait_s``."""

    def __init__(
        self,
        kind: str,
        *,
        running: int | None,
        waiting: int = 0,
        wait_s: float = 0.0,
        retry_after_s: float = 1.0,
        within: Admission | None = None,
    ) -> None:
        if (running is not None and running < 1) or waiting < 0 or wait_s < 0:
            raise ValueError("An admission needs running >= 1 (or None), waiting >= 0 and wait_s >= 0.")
        self.kind = kind
        self.running = running
        self.waiting = waiting
        self.wait_s = wait_s
        self.retry_after_s = retry_after_s
        self.within = within
        self._lock = threading.Lock()
        self._in_use = 0
        self._queue: deque[threading.Event] = deque()

    @property
    def in_use(self) -> int:
        """How many jobs hold a slot now."""
        return self._in_use

    @property
    def queued(self) -> int:
        """How many jobs wait for a slot now."""
        return len(self._queue)

    @contextmanager
    def admit(self, *, wait_s: float | None = None) -> Iterator[float]:
        """Hold a slot for the block, yielding the seconds waited; BusyError when none comes in time.

        wait_s shortens the wait (never lengthens it), e.g. to a request's own time limit.
        """
        started = time.monotonic()
        deadline = started + (self.wait_s if wait_s is None else max(0.0, min(wait_s, self.wait_s)))
        if self.within is not None:
            self.within._acquire(started, kind=self.kind)  # never waited for: it counts the waiting jobs too
        try:
            self._acquire(deadline)
        except BaseException:
            if self.within is not None:
                self.within._release()
            raise
        try:
            yield time.monotonic() - started
        finally:
            if self.within is not None:
                self.within._release()
            self._release()

    def _acquire(self, deadline: float, *, kind: str | None = None) -> None:
        with self._lock:
            if self.running is None or (self._in_use < self.running and not self._queue):
                self._in_use += 1
                return
            if len(self._queue) >= self.waiting or deadline <= time.monotonic():
                raise self._busy(kind, full=len(self._queue) >= self.waiting)
            turn = threading.Event()
            self._queue.append(turn)
        # a released slot passes straight to the first in the queue (set under the lock), so no one jumps it
        if turn.wait(max(0.0, deadline - time.monotonic())):
            return
        with self._lock:
            if turn.is_set():  # handed a slot just as the deadline passed: keep it
                return
            self._queue.remove(turn)
        raise self._busy(kind, full=False)

    def _release(self) -> None:
        with self._lock:
            if self._queue:
                self._queue.popleft().set()  # the slot changes hands; _in_use stays the same
            else:
                self._in_use -= 1

    def _busy(self, kind: str | None, *, full: bool) -> BusyError:
        what = kind or self.kind
        if kind and kind != self.kind:  # refused by the shared budget
            why = f"{self.running} jobs of {self.kind} work in all are running or waiting already"
        elif full:
            why = f"{self.running} {what} jobs are running and {self.waiting} waiting already"
        else:
            why = f"no {what} slot came free within the wait limit"
        return BusyError(
            f"The server is busy: {why}; try again in {math.ceil(self.retry_after_s)} s.",
            kind=what, retry_after_s=math.ceil(self.retry_after_s),
        )
