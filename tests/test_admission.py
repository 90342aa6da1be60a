"""Admission: slots, a bounded first-come queue, deadlines, a shared budget, BusyError with a retry time."""

from __future__ import annotations

import threading

import pytest

from mixing_kb.core.admission import Admission
from mixing_kb.core.errors import BusyError
from probes import wait_until


def _hold(admission: Admission, started: threading.Event, release: threading.Event, out: list) -> threading.Thread:
    def run():
        try:
            with admission.admit():
                started.set()
                release.wait(60)
                out.append("ran")
        except BusyError as exc:
            out.append(exc)
            started.set()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_a_full_queue_is_refused_at_once_with_a_retry_time():
    admission = Admission("sparql", running=1, waiting=0, wait_s=30.0, retry_after_s=2.5)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(admission, started, release, out)
    assert started.wait(10)
    with pytest.raises(BusyError) as caught:
        with admission.admit():
            pass
    release.set()
    holder.join(10)
    assert caught.value.status == 503 and caught.value.code == "busy"
    assert caught.value.fields == {"kind": "sparql", "retry_after_s": 3}
    assert out == ["ran"]


def test_a_waiter_gets_the_slot_released_before_its_deadline():
    admission = Admission("graph", running=1, waiting=1, wait_s=60.0)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(admission, started, release, out)
    assert started.wait(10)
    waiter_out: list = []
    waiter = _hold(admission, threading.Event(), threading.Event(), waiter_out)
    wait_until(lambda: admission.queued == 1, "the second job queueing")
    release.set()
    holder.join(10)
    wait_until(lambda: admission.in_use == 1 and admission.queued == 0, "the slot passing to the waiter")
    assert waiter.is_alive() and waiter_out == []  # it holds the slot it was handed, neither refused nor done


def test_a_waiter_past_its_deadline_is_refused_and_leaves_the_queue():
    admission = Admission("hermit", running=1, waiting=1, wait_s=0.05)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(admission, started, release, out)
    assert started.wait(10)
    with pytest.raises(BusyError, match="within the wait limit"):
        with admission.admit():
            pass
    assert admission.queued == 0
    release.set()
    holder.join(10)
    assert admission.in_use == 0


def test_a_shared_budget_caps_every_kind_together():
    budget = Admission("expensive", running=1)
    sparql = Admission("sparql", running=2, within=budget)
    graph = Admission("graph", running=2, within=budget)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(sparql, started, release, out)
    assert started.wait(10)
    with pytest.raises(BusyError, match="of expensive work in all") as caught:
        with graph.admit():
            pass
    assert caught.value.fields["kind"] == "graph"
    assert graph.in_use == 0  # its own slot was given back when the budget refused it
    release.set()
    holder.join(10)
    with graph.admit() as waited:
        assert budget.in_use == 1 and waited >= 0


def test_slots_come_back_when_the_job_raises():
    admission = Admission("upload", running=1)
    with pytest.raises(RuntimeError):
        with admission.admit():
            raise RuntimeError("parse failed")
    assert admission.in_use == 0
    with admission.admit():
        assert admission.in_use == 1


def test_the_budget_counts_waiting_jobs_and_is_never_waited_for():
    budget = Admission("expensive", running=2)
    sparql = Admission("sparql", running=1, waiting=5, wait_s=60.0, within=budget)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(sparql, started, release, out)
    assert started.wait(10)
    waiter_out: list = []
    waiter = _hold(sparql, threading.Event(), release, waiter_out)
    wait_until(lambda: sparql.queued == 1, "the second job queueing")
    assert budget.in_use == 2  # the one waiting holds a budget slot as the one running does
    with pytest.raises(BusyError, match="2 jobs of expensive work in all are running or waiting"):
        with sparql.admit():  # its own queue has room, the budget has none: refused at once
            pass
    assert sparql.queued == 1 and budget.in_use == 2
    release.set()
    holder.join(10)
    waiter.join(10)
    assert out == ["ran"] and waiter_out == ["ran"] and budget.in_use == 0 and sparql.in_use == 0


def test_a_shorter_wait_asked_for_is_kept_and_a_longer_one_capped():
    admission = Admission("sparql", running=1, waiting=1, wait_s=60.0)
    started, release, out = threading.Event(), threading.Event(), []
    holder = _hold(admission, started, release, out)
    assert started.wait(10)
    with pytest.raises(BusyError, match="within the wait limit"):
        with admission.admit(wait_s=0.05):
            pass
    release.set()
    holder.join(10)
    short = Admission("graph", running=1, waiting=1, wait_s=0.05)
    started, release = threading.Event(), threading.Event()
    holder = _hold(short, started, release, [])
    assert started.wait(10)
    with pytest.raises(BusyError, match="within the wait limit"):
        with short.admit(wait_s=3600.0):  # never past the configured wait
            pass
    release.set()
    holder.join(10)


def test_no_limit_at_all_when_running_is_none():
    admission = Admission("sparql", running=None)
    with admission.admit(), admission.admit(), admission.admit():
        assert admission.in_use == 3
    assert admission.in_use == 0
