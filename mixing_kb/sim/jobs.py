"""Simulation jobs: a bounded queue, each run in a spawned worker process with a time limit, results on disk.

A job is a folder ``<root>/<id>/`` holding ``job.json`` (the inference answer and settings), ``status.json``
(written only by the server process that owns the job) and, once done, the run's files with ``result.json``
last. Every file is written to a temporary name and renamed into place, so a reader never sees half a file and a
restart finds every finished job as it was.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import re
import secrets
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

from mixing_kb.core.errors import (
    MixingError,
    QueueFullError,
    SimulationNotFoundError,
    SimulationNotReadyError,
    SimulationTimeoutError,
    WorkerDiedError,
)
from mixing_kb.core.models import Inference

STATUSES = ("queued", "running", "done", "failed")
FILES = ("snapshot.png", "trajectory.svg", "planned.csv", "executed.csv")
_ID = re.compile(r"^[A-Za-z0-9_-]{22}$")


def write_atomic(path: Path, data: bytes) -> None:
    """Write data to path so that readers see the old file or the whole new one, never a part."""
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_run(folder: Path, files: dict[str, bytes]) -> None:
    """A finished run's files into folder, result.json last: its presence means the rest is there."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        if name != "result.json":
            write_atomic(folder / name, data)
    write_atomic(folder / "result.json", files["result.json"])


def _work(folder: str, inference: dict, settings: dict, conn) -> None:
    """The worker process: run one simulation, write its files, tell the server how it went."""
    from .plan import Settings, simulate

    def progress(fraction: float, phase: str) -> None:
        conn.send(("progress", float(fraction), phase))

    try:
        run = simulate(Inference.model_validate(inference), Settings(**settings), progress=progress)
        write_run(Path(folder), run.files())
        conn.send(("done",))
    except MixingError as exc:
        conn.send(("failed", exc.to_dict()["error"]))
    except Exception as exc:  # noqa: BLE001 - whatever pybullet raises, the job must end with a reason
        conn.send(("failed", {"code": "simulation_failed", "message": f"The simulation stopped: {type(exc).__name__}: {exc}"}))
    finally:
        conn.close()


def _alive(pid: int) -> bool:
    if pid <= 0:  # 0 and -1 would ask about a whole process group
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class SimulationJobs:
    """The simulations of one server process: a bounded queue, worker processes, job folders under root."""

    def __init__(self, root: Path, *, workers: int = 1, max_queued: int = 8, timeout_s: float = 120.0) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.workers = max(1, int(workers))
        self.max_queued = int(max_queued)
        self.timeout_s = float(timeout_s)
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._queue: deque[str] = deque()
        self._processes: dict[str, Any] = {}
        self._threads: list[threading.Thread] = []
        self._closed = False
        self._recover()

    # ---- asking

    def submit(self, inference: Inference, settings: dict[str, Any] | None = None) -> str:
        """Queue one simulation of an inference answer; QueueFullError when max_queued are waiting already."""
        settings = dict(settings or {})
        with self._lock:
            if len(self._queue) >= self.max_queued:
                raise QueueFullError(
                    f"{len(self._queue)} simulations are waiting already, as many as this server queues; "
                    "try again when one has finished.", limit=self.max_queued,
                )
            job_id = secrets.token_urlsafe(16)
            folder = self.root / job_id
            folder.mkdir()
            write_atomic(folder / "job.json", json.dumps(
                {"inference": inference.model_dump(mode="json"), "settings": settings, "created": time.time()}, ensure_ascii=False
            ).encode())
            self._set(job_id, status="queued", progress=0.0)
            self._queue.append(job_id)
            self._start_threads()
            self._wake.notify()
        return job_id

    def get(self, job_id: str) -> dict[str, Any]:
        """{"id", "status", "progress", "phase", "result", "error"} of one job."""
        status = self._status(job_id)
        result = None
        if status["status"] == "done":
            result = json.loads((self.root / job_id / "result.json").read_text(encoding="utf-8"))
        return {
            "id": job_id, "status": status["status"], "progress": status["progress"], "phase": status.get("phase"),
            "result": result, "error": status.get("error"),
        }

    def file(self, job_id: str, name: str) -> Path:
        """The path of one of a finished job's files; SimulationNotReadyError before it is done."""
        status = self._status(job_id)
        if name not in FILES:
            raise SimulationNotFoundError(f"A simulation has no file {name!r}; its files are {', '.join(FILES)}.")
        if status["status"] != "done":
            raise SimulationNotReadyError(
                f"The simulation is {status['status']}; its {name} is there once it is done.", status=status["status"],
            )
        return self.root / job_id / name

    def worker_pid(self, job_id: str) -> int | None:
        """The process id of the worker running job_id, while it runs."""
        with self._lock:
            proc = self._processes.get(job_id)
            return proc.pid if proc is not None else None

    def close(self) -> None:
        """Stop taking jobs, kill the running workers and wait for the threads."""
        with self._lock:
            self._closed = True
            procs = list(self._processes.values())
            self._wake.notify_all()
        for proc in procs:
            proc.kill()
        for thread in self._threads:
            thread.join(timeout=10)

    # ---- status files

    def _status(self, job_id: str) -> dict[str, Any]:
        path = self.root / job_id / "status.json" if _ID.match(job_id or "") else None
        if path is None or not path.is_file():
            raise SimulationNotFoundError(f"No simulation has the id {job_id!r}.", id=job_id)
        return json.loads(path.read_text(encoding="utf-8"))

    def _set(self, job_id: str, **fields: Any) -> None:
        path = self.root / job_id / "status.json"
        status = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
        status.update(fields, owner=os.getpid(), updated=time.time())
        write_atomic(path, json.dumps(status, ensure_ascii=False).encode())

    def _recover(self) -> None:
        """Jobs a stopped server left queued or running are failed, unless their result got written."""
        for folder in self.root.iterdir():
            status_path = folder / "status.json"
            if not _ID.match(folder.name) or not status_path.is_file():
                continue
            try:
                status = json.loads(status_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if status.get("status") in ("done", "failed") or _alive(int(status.get("owner") or 0)):
                continue
            if (folder / "result.json").exists():
                self._set(folder.name, status="done", progress=1.0, error=None)
            else:
                error = WorkerDiedError("The server running this simulation stopped before it finished.", exit_code=None)
                self._set(folder.name, status="failed", error=error.to_dict()["error"])

    # ---- running

    def _start_threads(self) -> None:
        while len(self._threads) < self.workers:
            thread = threading.Thread(target=self._loop, name=f"simulation-{len(self._threads)}", daemon=True)
            self._threads.append(thread)
            thread.start()

    def _loop(self) -> None:
        while True:
            with self._lock:
                while not self._queue and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
                job_id = self._queue.popleft()
            try:
                self._run(job_id)
            except Exception as exc:  # noqa: BLE001 - one broken job folder must not stop the queue
                self._set(job_id, status="failed", error={"code": "simulation_failed", "message": f"The job could not run: {exc}"})

    def _run(self, job_id: str) -> None:
        folder = self.root / job_id
        job = json.loads((folder / "job.json").read_text(encoding="utf-8"))
        receive, send = self._context.Pipe(duplex=False)
        proc = self._context.Process(
            target=_work, args=(str(folder), job["inference"], job["settings"], send), name=f"simulation {job_id}", daemon=True,
        )
        with self._lock:
            if self._closed:
                return
            proc.start()
            self._processes[job_id] = proc
        send.close()  # the worker holds the only writing end now: its end means EOF here
        self._set(job_id, status="running", progress=0.0, pid=proc.pid, started=time.time())
        deadline = time.monotonic() + self.timeout_s
        outcome: tuple | None = None
        progress = 0.0
        try:
            while outcome is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    proc.kill()
                    error = SimulationTimeoutError(
                        f"The simulation ran past its limit of {self.timeout_s:g} s and was stopped.", limit_s=self.timeout_s,
                    )
                    outcome = ("failed", error.to_dict()["error"])
                    break
                if not receive.poll(min(left, 0.5)):
                    continue
                try:
                    message = receive.recv()
                except (EOFError, OSError):
                    break
                if message[0] == "progress":
                    progress = max(progress, min(1.0, message[1]))
                    self._set(job_id, progress=round(progress, 4), phase=message[2])
                else:
                    outcome = message
        finally:
            receive.close()
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
                proc.join()
            with self._lock:
                self._processes.pop(job_id, None)
        if outcome is None:
            code = proc.exitcode
            how = f"was killed by signal {-code}" if code is not None and code < 0 else f"exited with status {code}"
            error = WorkerDiedError(f"The worker process {how} before the simulation finished.", exit_code=code)
            outcome = ("failed", error.to_dict()["error"])
        if outcome[0] == "done" and (folder / "result.json").exists():
            self._set(job_id, status="done", progress=1.0, phase="done", error=None)
        else:
            self._set(job_id, status="failed", error=outcome[1] if len(outcome) > 1 else None)
