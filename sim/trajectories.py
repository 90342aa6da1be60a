"""Mixing motions as tool-centre trajectories in the container's frame (numpy only).

Interface (fixed; the simulation builds on it):

    plan_motion(motion: dict, *, container: tuple[float, float, float], tool: tuple[float, float, float] | None = None,
                density: float = DEFAULT_DENSITY, repetitions: int | None = None) -> Trajectory
        motion is one entry of the inference answer's "motions" list: {"name", "parameters", "action_radius":
        {"upper", "lower"}, "feasible"}. Points are (x, y, z) in metres in the container's frame: origin on the
        container's axis at the mixing height, z up (z < 0 is deeper, only CircularDivingToInnerMotion uses it,
        within the container's height). Raises ValueError for an infeasible motion unless force=True is given.

    plan_sequence(motions: list[dict], *, container, tool=None, density=DEFAULT_DENSITY, repetitions=None,
                  force: bool = False) -> Trajectory
        The motions of a compound motion (or a single one) one after the other, joined by smooth transitions;
        Trajectory.segments names which slice of points belongs to which motion or transition.

    Trajectory: frozen dataclass with points (N, 3) float array, segments: tuple[Segment(name, start, stop)],
        motions: tuple[str, ...]; methods to_json() -> dict, to_csv() -> str, to_svg(executed=None) -> str
        (a top-down plot of the planned path, and of an executed (M, 3) path when given, with the action radii
        and the container's rim drawn), max_radius() -> float (largest distance from the axis).
"""
