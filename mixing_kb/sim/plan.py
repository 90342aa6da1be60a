"""The task tree as phases of one pybullet run: pick up the tool, mix in the held container, put it back; measured."""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pybullet

from mixing_kb.core.errors import InfeasibleMotionError, PhaseFailedError
from mixing_kb.core.models import Inference

from . import trajectories
from .robot import DOWN, FINGER_OPEN, HAND_LINK
from .scene import ROBOT_BASE, Scene
from .settings import Settings, Sized, check

ROBOT = "Franka Emika Panda (pybullet_data franka_panda/panda.urdf), fixed on the table"
FIXTURE = ("The container is held by a fixture, a fixed constraint to the world, in place of the second arm "
           "the task tree's 'hold container' step asks for; the single Panda holds the tool.")
Progress = Callable[[float, str], None]
FREE_SHARES = 5.75  # the free-move phases' weights below, in units of one free move


@dataclass
class Run:
    """What one simulation gives back: the result JSON, the trajectories, the pictures."""

    result: dict[str, Any]
    planned: trajectories.Trajectory
    executed: np.ndarray
    snapshot_png: bytes
    svg: str

    def files(self) -> dict[str, bytes]:
        """The files of a finished run by name: result.json, snapshot.png, trajectory.svg, planned.csv, executed.csv."""
        return {
            "result.json": json.dumps(self.result, ensure_ascii=False).encode(),
            "snapshot.png": self.snapshot_png,
            "trajectory.svg": self.svg.encode(),
            "planned.csv": self.planned.to_csv().encode(),
            "executed.csv": executed_csv(self.executed).encode(),
        }


def executed_csv(points: np.ndarray) -> str:
    """The executed tip positions as CSV (container frame, metres)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["index", "x", "y", "z"])
    for i, (x, y, z) in enumerate(points):
        writer.writerow([i, f"{x:.6f}", f"{y:.6f}", f"{z:.6f}"])
    return out.getvalue()


class _Failure(Exception):
    """A phase could not do its job; the message says why."""


def simulate(inference: Inference, settings: Settings | None = None, *, progress: Progress | None = None) -> Run:
    """Run the inferred task tree on a Panda in a headless pybullet world and measure it."""
    settings = settings or Settings()
    tool, container = check(inference, force=settings.force)
    return _Plan(inference, settings, progress, tool, container).run()


class _Plan:
    """One run: the scene, the phases done so far and the measurements."""

    def __init__(
        self, inference: Inference, settings: Settings, progress: Progress | None, tool: Sized, container: Sized,
    ) -> None:
        self.inference = inference
        self.settings = settings
        self.report = progress or (lambda fraction, phase: None)
        self.tool, self.container = tool, container
        self.tool_dims, self.container_dims = tool.dimensions, container.dimensions
        self.motions = inference.motions
        kwargs: dict[str, Any] = {"container": self.container_dims, "tool": self.tool_dims, "force": settings.force}
        if settings.density is not None:
            kwargs["density"] = settings.density
        if settings.repetitions is not None:
            kwargs["repetitions"] = settings.repetitions
        try:
            self.trajectory = trajectories.plan_sequence(self.motions, **kwargs)
        except ValueError as exc:
            raise InfeasibleMotionError(
                f"No trajectory can be planned: {exc}", motions=[m.name for m in self.motions]
            ) from exc
        self.phases: list[dict[str, Any]] = []
        self.executed = np.zeros((0, 3))
        self.snapshot_png = b""
        self.tip_local: np.ndarray | None = None
        self.grasp: int | None = None
        self._q_prev: np.ndarray | None = None
        n = len(self.trajectory.points)
        # progress weights: a free move counts like a short motion, the mixing phases by their waypoints
        self._weights = {"free": max(40, n // 12)}
        self._total = FREE_SHARES * self._weights["free"] + n
        self._done = 0.0

    # ---- phases

    @contextmanager
    def _phase(self, name: str, step: int, weight: float) -> Iterator[None]:
        scene = self.scene
        start, steps0, contacts0 = time.perf_counter(), scene.steps, scene.contact_steps
        self.report(self._done / self._total, name)
        record = {"name": name, "ok": True, "wall_time_s": 0.0, "sim_time_s": 0.0, "contacts": 0,
                  "task_tree_step": step}
        try:
            yield
        except _Failure as exc:
            record["ok"] = False
            record["reason"] = str(exc)
        record["wall_time_s"] = round(time.perf_counter() - start, 4)
        record["sim_time_s"] = round((scene.steps - steps0) * scene.timestep, 4)
        record["contacts"] = scene.contact_steps - contacts0
        self.phases.append(record)
        if not record["ok"]:
            raise PhaseFailedError(f"The phase {name!r} failed: {record['reason']}", phase=name, phases=self.phases)
        self._done += weight
        self.report(self._done / self._total, name)

    def run(self) -> Run:
        s = self.settings
        wall0 = time.perf_counter()
        self.report(0.0, "build scene")
        self.scene = Scene(
            container=self.container_dims, tool=self.tool_dims, tool_name=self.tool.name,
            timestep=s.timestep, solver_iterations=s.solver_iterations,
            robot_options={"ik_iterations": s.ik_iterations, "position_gain": s.position_gain,
                           "velocity_gain": s.velocity_gain},
        )
        try:
            self._steps()
            result = self._result(time.perf_counter() - wall0)
        finally:
            self.scene.close()
        self.report(1.0, "done")
        return Run(result, self.trajectory, self.executed, self.snapshot_png,
                   self.trajectory.to_svg(executed=self.executed))

    def _steps(self) -> None:
        scene, s = self.scene, self.settings
        free = self._weights["free"]
        tool = scene.tool
        stand_pos, _ = scene.tool_stand_pose()
        top = np.array(stand_pos) + np.array(tool.top)
        grasp_at = top - np.array([0, 0, 0.004])  # the handle's end just under the palm
        above_rim = scene.container.rim + 0.04
        self.origin = self._mixing_origin()
        start = self.origin + self.trajectory.points[0]

        with self._phase("go to tool", 1, free):
            scene.robot.grip(FINGER_OPEN)
            self._move(grasp_at + [0, 0, 0.08], tip=False, what="above the tool's handle")
            self._move(grasp_at, tip=False, what="around the tool's handle", tolerance=0.004)
        with self._phase("grasp tool", 1, free / 2):
            self._grasp()
        with self._phase("lift tool", 1, free / 2):
            self._move(self._tip() + [0, 0, above_rim - self._tip()[2] + 0.02], tip=True, what="up with the tool")
        with self._phase("go to container", 2, free):
            self._move(np.array([start[0], start[1], above_rim]), tip=True, what="above the container")
        with self._phase("hold container", 3, free / 4):
            scene.hold_container()
            self.scene.step(s.substeps)
        with self._phase("move tool to start pose", 4, free / 2):
            self._move(start, tip=True, what="to the motion's start pose", tolerance=0.005 if not s.force else math.inf)
        for step, (label, lo, hi) in enumerate(self._motion_slices(), 5):
            with self._phase(f"execute {label}", step, hi - lo):
                self._mix(lo, hi, f"execute {label}")
        after = len(self.inference.task_tree) - 1
        with self._phase("lift tool from container", after, free / 2):
            tip = self._tip()
            self._move(np.array([tip[0], tip[1], above_rim]), tip=True, what="out of the container",
                       tolerance=s.reach_tolerance if not s.force else math.inf)
        with self._phase("put tool back", after, free):
            tip_home = np.array(stand_pos) + np.array(tool.tip)
            self._move(tip_home + [0, 0, above_rim - tip_home[2]], tip=True, what="above the tool stand")
            self._move(tip_home, tip=True, what="into the tool stand", tolerance=0.006)
        with self._phase("release tool", after + 1, free / 2):
            self._release()

    # ---- moving

    def _mixing_origin(self) -> np.ndarray:
        """The container frame's origin: on the axis, the deepest waypoint `clearance` above the inside of the floor."""
        c = self.scene.container
        lowest = min(0.0, float(self.trajectory.points[:, 2].min()))
        return np.array([c.centre[0], c.centre[1], c.floor_top + self.settings.clearance - lowest])

    def _tip(self) -> np.ndarray:
        return self.scene.tool_tip()

    def _point(self, tip: bool) -> np.ndarray:
        return self._tip() if tip else self.scene.robot.grasp_pose()[0]

    def _goto(self, point: np.ndarray, tip: bool) -> None:
        """Command one waypoint of the tip (or of the grasp point) and step the physics through it."""
        robot = self.scene.robot
        target = point - self._tip_offset() if tip else point
        q = robot.ik(target, DOWN)
        n = self.settings.substeps
        if self._q_prev is None:
            robot.command(q)
            self.scene.step(n)
        else:
            # a ramp between waypoints with its velocity fed forward; pybullet's motor carries a joint on by the
            # target velocity through the step, so each step's position target is where the step starts
            # (a constant target left the tip 2.6 mm ahead, a ramp to the step's end 1.3 mm, this 0.04 mm)
            velocity = (q - self._q_prev) / self.settings.waypoint_dt
            for j in range(n):
                robot.command(self._q_prev + (q - self._q_prev) * (j / n), velocity)
                self.scene.step(1)
        self._q_prev = q

    def _tip_offset(self) -> np.ndarray:
        """Where the tip is from the grasp point, in the world, for a gripper pointing down."""
        assert self.tip_local is not None, "the tip is followed only once the tool is grasped"
        return np.array(self.scene.client.multiplyTransforms([0, 0, 0], DOWN, self.tip_local.tolist(), [0, 0, 0, 1])[0])

    def _move(self, goal, *, tip: bool, what: str, tolerance: float | None = None) -> None:
        """A straight, smoothly timed move of the tip or grasp point to goal; fails if it ends beyond tolerance."""
        s = self.settings
        tolerance = s.reach_tolerance if tolerance is None else tolerance
        goal = np.asarray(goal, dtype=float)
        begin = self._point(tip)
        n = max(2, math.ceil(np.linalg.norm(goal - begin) / (s.speed * s.waypoint_dt)))
        for k in range(1, n + 1):
            u = k / n
            self._goto(begin + (goal - begin) * (u * u * (3 - 2 * u)), tip)
        for _ in range(30):  # settle
            error = float(np.linalg.norm(self._point(tip) - goal))
            if error < min(tolerance, 0.002):
                break
            self._goto(goal, tip)
        error = float(np.linalg.norm(self._point(tip) - goal))
        if error > tolerance:
            part = "tool tip" if tip else "gripper"
            raise _Failure(f"moving {what}, the {part} stopped {error * 1000:.0f} mm from its goal "
                           f"(at most {tolerance * 1000:.0f} mm allowed)")

    def _grasp(self) -> None:
        """Close the fingers on the handle, then weld tool to hand (frames relative to each link's centre of mass)."""
        scene, robot, c = self.scene, self.scene.robot, self.scene.client
        robot.grip(0.0, force=40)
        for _ in range(60):
            scene.step(2)
            if abs(robot.fingers() - scene.tool.handle_radius) < 0.0015:
                break
        width = robot.fingers()
        if width < scene.tool.handle_radius * 0.5:
            raise _Failure(f"the fingers closed to {2 * width * 1000:.0f} mm without the handle between them")
        hand_pos, hand_orn = robot.link_com_pose(HAND_LINK)
        tool_pos, tool_orn = scene.tool_pose()
        inv_pos, inv_orn = c.invertTransform(hand_pos, hand_orn)
        rel_pos, rel_orn = c.multiplyTransforms(inv_pos, inv_orn, tool_pos, tool_orn)
        self.grasp = c.createConstraint(robot.id, HAND_LINK, scene.tool.id, -1, pybullet.JOINT_FIXED, [0, 0, 0],
                                        rel_pos, [0, 0, 0], parentFrameOrientation=rel_orn)
        c.changeConstraint(self.grasp, maxForce=500)
        # the weld holds the tool; finger contacts on top of it would only fight the constraint
        for link in robot.links():
            for tool_link in (-1, 0):
                c.setCollisionFilterPair(robot.id, scene.tool.id, link, tool_link, 0)
        scene.release_stand()
        scene.step(self.settings.substeps)
        grasp_pos, grasp_orn = robot.grasp_pose()
        inv_pos, inv_orn = c.invertTransform(grasp_pos.tolist(), grasp_orn.tolist())
        self.tip_local = np.array(c.multiplyTransforms(inv_pos, inv_orn, self._tip().tolist(), [0, 0, 0, 1])[0])

    def _release(self) -> None:
        """Leave the tool in its stand, open the fingers, raise the hand; let go of the container."""
        scene, robot, c = self.scene, self.scene.robot, self.scene.client
        scene.return_to_stand()
        c.removeConstraint(self.grasp)
        self.grasp = None
        robot.grip(FINGER_OPEN)
        scene.step(6 * self.settings.substeps)
        self._move(robot.grasp_pose()[0] + [0, 0, 0.08], tip=False, what="up from the tool")
        scene.release_container()

    # ---- mixing

    def _motion_slices(self) -> list[tuple[str, int, int]]:
        """One slice of waypoints per motion of the sequence; a transition belongs to the motion it leads into."""
        n = len(self.trajectory.points)
        slices: list[tuple[str, int, int]] = []
        begin = 0
        for seg in self.trajectory.segments:
            if seg.name in self.trajectory.motions:
                slices.append((seg.name, begin, seg.stop))
                begin = seg.stop
        if not slices:
            return [(" then ".join(self.trajectory.motions) or "motion", 0, n)]
        slices[-1] = (slices[-1][0], slices[-1][1], n)
        return slices

    def _mix(self, lo: int, hi: int, phase: str) -> None:
        """Track waypoints lo..hi of the trajectory with the tip, recording where the tip really went."""
        points = self.trajectory.points
        executed = np.zeros((hi - lo, 3))
        shot = lo + (hi - lo) * 2 // 5 if not self.snapshot_png else -1
        every = max(1, (hi - lo) // 20)
        for i in range(lo, hi):
            self._goto(self.origin + points[i], tip=True)
            executed[i - lo] = self._tip() - self.origin
            if i == shot:
                w, h = self.settings.snapshot_size
                self.snapshot_png = self.scene.snapshot(w, h)
            if (i - lo) % every == 0:
                self.report((self._done + i - lo) / self._total, phase)
        self.executed = np.vstack([self.executed, executed])

    # ---- the result

    def _result(self, wall: float) -> dict[str, Any]:
        planned = self.trajectory.points
        error_mm = np.linalg.norm(self.executed - planned[: len(self.executed)], axis=1) * 1000
        radius = np.hypot(self.executed[:, 0], self.executed[:, 1])
        scene = self.scene
        moved = np.linalg.norm(scene.container_position()[:2] - np.array(scene.container.centre)) * 1000
        return {
            "motions": [m.name for m in self.motions],
            "feasible": all(m.feasible is not False for m in self.motions),
            "forced": self.settings.force,
            "metrics": {
                "tracking_error_mm": {"mean": round(float(error_mm.mean()), 3), "max": round(float(error_mm.max()), 3)},
                "tool_container_contacts": int(scene.contact_steps),
                "max_radius_m": round(float(radius.max()), 5),
                "waypoints": int(len(planned)),
                "sim_time_s": round(scene.sim_time, 3),
                "wall_time_s": round(wall, 3),
                "realtime_factor": round(scene.sim_time / wall, 2),
                "planned_max_radius_m": round(float(self.trajectory.max_radius()), 5),
                "action_radius_m": [m.action_radius.model_dump() if m.action_radius else None for m in self.motions],
                "container_moved_mm": round(float(moved), 3),
            },
            "phases": self.phases,
            "setup": {
                "robot": ROBOT,
                "robot_base": list(ROBOT_BASE),
                "container_holder": FIXTURE,
                "tool": {"name": self.tool.label, "dimensions": list(self.tool_dims), "head": scene.tool.kind},
                "container": {"name": self.container.label, "dimensions": list(self.container_dims),
                              "wall_segments": scene.container.segments},
                "settings": {k: v for k, v in asdict(self.settings).items() if k != "snapshot_size"},
                "frame": "container: origin on its axis at the mixing height "
                         f"({self.settings.clearance * 1000:.0f} mm above the inside of its floor), z up, metres",
            },
            "trajectory": {
                "planned": self.trajectory.to_json(),
                "executed": np.round(self.executed, 5).tolist(),
            },
            "warnings": list(self.inference.warnings),
        }
