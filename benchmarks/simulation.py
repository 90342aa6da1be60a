"""Simulation speed and accuracy: the whole task-tree plan per case, in this process and through the job queue.

Every case covers one motion type in one container (the rule table picks the motion); each runs --repeats times
and reports its median wall time, CPU time, the realtime factor (simulated / wall time), the tracking error of the
tool tip and the steps with tool-container contact. One forced case (a whisk in a pasta bowl) shows the contacts
the goals rule out for feasible motions. The queue line times POST-to-done of one job in a spawned worker, the way
the API runs it.

    python benchmarks/simulation.py [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from goals import report  # noqa: E402

sys.path.insert(0, str(ROOT))

import mixing_kb  # noqa: E402
from mixing_kb.sim.jobs import SimulationJobs  # noqa: E402
from mixing_kb.sim.plan import simulate  # noqa: E402
from mixing_kb.sim.settings import Settings  # noqa: E402

CASES = [
    ("stir", ["milk"], "wooden spoon", "pot"),
    ("stir", ["milk"], "wooden spoon", "salad bowl"),
    ("mix", ["milk", "flour"], "whisk", "pot"),
    ("mix", ["milk", "flour"], "whisk", "salad bowl"),
    ("beat", ["butter"], "fork", "pot"),
    ("beat", ["butter"], "fork", "salad bowl"),
    ("fold", ["flour"], "spoon", "pot"),
    ("fold", ["flour"], "wooden spoon", "salad bowl"),
    ("stir", ["butter"], "whisk", "pot"),
    ("stir", ["butter"], "whisk", "salad bowl"),
    ("whisk", ["eggs"], "whisk", "bowl"),
]
FORCED = ("stir", ["milk"], "whisk", "pasta bowl")
GOAL_WALL_S = 5.0
GOAL_ERROR_MM = 5.0


def infer(case):
    task, ingredients, tool, container = case
    return mixing_kb.infer(task=task, ingredients=ingredients, tool=tool, container=container)


def measure(case, settings: Settings, repeats: int) -> dict:
    """Median wall and CPU time of repeats runs, and the last run's metrics."""
    inference = infer(case)
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        run = simulate(inference, settings)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    metrics = run.result["metrics"]
    return {"case": case, "motions": run.result["motions"], "wall": statistics.median(walls), "worst": max(walls),
            "cpu": statistics.median(cpus), "metrics": metrics, "phases_ok": all(p["ok"] for p in run.result["phases"])}


def through_queue(case, folder: Path) -> float:
    """Seconds from submit to done of one job in a spawned worker process."""
    jobs = SimulationJobs(folder, workers=1, max_queued=2, timeout_s=120)
    try:
        start = time.perf_counter()
        job = jobs.submit(infer(case), {})
        while jobs.get(job)["status"] not in ("done", "failed"):
            time.sleep(0.01)
        took = time.perf_counter() - start
        assert jobs.get(job)["status"] == "done", jobs.get(job)["error"]
        return took
    finally:
        jobs.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one run per case, no queue timing")
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    settings = Settings()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start; {repeats} run(s) per case, median")
    print(f"settings: {settings.substeps} physics steps of {settings.timestep * 1000:.2f} ms per waypoint, "
          f"IK {settings.ik_iterations} iterations, "
          f"density {'default' if settings.density is None else settings.density}\n")
    header = (f"{'task':6} {'ingredients':12} {'tool':13} {'container':11} {'motions':28} {'wayp.':>6} {'sim s':>6} "
              f"{'wall s':>7} {'worst':>6} {'cpu s':>6} {'RTF':>5} {'err mean':>9} {'err max':>8} {'contacts':>8}")
    print(header)
    print("-" * len(header))
    rows = [measure(case, settings, repeats) for case in CASES]
    forced = measure(FORCED, Settings(force=True), 1)
    for row in [*rows, forced]:
        task, ingredients, tool, container = row["case"]
        m = row["metrics"]
        motions = "+".join(x.removesuffix("Motion") for x in row["motions"]) + (" (forced)" if row is forced else "")
        print(f"{task:6} {'+'.join(ingredients):12} {tool:13} {container:11} {motions:28} {m['waypoints']:6d} "
              f"{m['sim_time_s']:6.2f} {row['wall']:7.2f} {row['worst']:6.2f} {row['cpu']:6.2f} "
              f"{m['sim_time_s'] / row['wall']:5.1f} "
              f"{m['tracking_error_mm']['mean']:8.3f}  {m['tracking_error_mm']['max']:7.3f} "
              f"{m['tool_container_contacts']:8d}")
    if not args.quick:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            queued = through_queue(CASES[2], Path(tmp))
        print(f"\nthrough the job queue (spawned worker, scene, plan, files written): {queued:.2f} s "
              f"for {CASES[2][2]} in the {CASES[2][3]}")
    worst = max(r["worst"] for r in rows)
    error = max(r["metrics"]["tracking_error_mm"]["max"] for r in rows)
    contacts = sum(r["metrics"]["tool_container_contacts"] for r in rows)
    return report([
        (f"every plan completes, every phase ok ({sum(r['phases_ok'] for r in rows)}/{len(rows)})",
         all(r["phases_ok"] for r in rows)),
        (f"a full plan in under {GOAL_WALL_S:g} s wall time (slowest run {worst:.2f} s)", worst < GOAL_WALL_S),
        (f"max tracking error at most {GOAL_ERROR_MM:g} mm (worst {error:.3f} mm)", error <= GOAL_ERROR_MM),
        (f"zero tool-container contacts for feasible motions ({contacts})", contacts == 0),
        (f"the forced motion beyond the rim shows contacts ({forced['metrics']['tool_container_contacts']})",
         forced["metrics"]["tool_container_contacts"] > 0),
    ])


if __name__ == "__main__":
    sys.exit(main())
