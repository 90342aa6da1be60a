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



_RESTRICT = """\
import json, resource, signal, sys
_most = json.loads(sys.argv[1])
if _most is not None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # so that a write past the limit fails with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (_most, _most))
ARGS = json.loads(sys.argv[2])
"""
# a mount namespace of its own, in which the folder is bound onto itself read-only: for that process alone
_READ_ONLY = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" "$0" && exec "$@"'


def run_restricted(code: str, args=None, *, read_only: str | None = None, max_file_bytes: int | None = None):
    """Run code in a new Python process that sees the folder read_only read-only, or may write no file over
    max_file_bytes; return what it printed, as JSON.

    The kernel refuses such a process's writes for real (EROFS, EFBIG), which root in the test process never
    meets. The code finds args as ARGS and prints one JSON value.
    """
    import json
    import subprocess

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.path.join(root, "tests")])}
    command = [sys.executable, "-c", _RESTRICT + code, json.dumps(max_file_bytes), json.dumps(args)]
    if read_only is not None:
        command = ["unshare", "--map-root-user", "--mount", "sh", "-c", _READ_ONLY, read_only, *command]
    done = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, timeout=HANG_S)
    if done.returncode != 0:
        raise AssertionError(f"the restricted process failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])
