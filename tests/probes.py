"""What tests wait on and watch instead of the clock.

Conditions polled to a hang guard, parser calls, a process's CPU time.
"""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager

# A hang guard, not a speed limit: far past what the slowest machine needs, so only a real hang reaches it.
HANG_S = 120.0
PARSERS = ("pyoxigraph", "pyhornedowl")


def wait_until(condition, what: str, *, timeout_s: float = HANG_S, every_s: float = 0.01):
    """Poll condition() until it gives something true and return it; fail naming what never happened."""
    deadline = time.monotonic() + timeout_s
    while True:
        found = condition()
        if found:
            return found
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within the {timeout_s:g} s hang guard")
        time.sleep(every_s)


@contextmanager
def parser_calls():
    """The RDF and OWL parser functions (pyoxigraph, py-horned-owl) called from this thread while active."""
    calls: list[str] = []

    def profile(frame, event, arg):
        if event == "c_call" and (getattr(arg, "__module__", None) or "").startswith(PARSERS):
            calls.append(f"{arg.__module__}.{arg.__name__}")

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        yield calls
    finally:
        sys.setprofile(previous)


def cpu_seconds(pid: int) -> float:
    """The CPU time a process has used, user and system, from /proc."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
