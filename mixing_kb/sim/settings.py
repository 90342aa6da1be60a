"""What a simulation is asked to do: its settings, read from a request, and the checks before a run (no pybullet)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from mixing_kb.core.errors import InfeasibleMotionError, MissingDimensionsError, RequestError

REQUEST_FIELDS = ("force", "density", "repetitions")
# a run stays well inside its time limit: 4 × the trajectory's default density, 10 repetitions of a motion
MAX_DENSITY = 1000.0
MAX_REPETITIONS = 10


@dataclass(frozen=True)
class Settings:
    """How one run is planned and stepped; force, density and repetitions come from the request."""

    force: bool = False
    density: float | None = None  # waypoints per metre of path (the trajectory module's default when None)
    repetitions: int | None = None
    timestep: float = 1 / 240
    substeps: int = 4  # physics steps per waypoint
    solver_iterations: int = 50
    ik_iterations: int = 60
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    clearance: float = 0.012  # the tip's height above the inside of the container's floor while mixing
    speed: float = 0.5  # metres per second of the free moves
    reach_tolerance: float = 0.01  # how far from its goal a free move may end
    snapshot_size: tuple[int, int] = (640, 480)

    @property
    def waypoint_dt(self) -> float:
        return self.substeps * self.timestep

    @classmethod
    def from_json(cls, data: Any) -> "Settings":
        """The request's "settings" object; RequestError names the first thing wrong."""
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise RequestError('"settings" must be an object such as {"force": true, "repetitions": 2}.', field="settings")
        unknown = sorted(set(data) - set(REQUEST_FIELDS))
        if unknown:
            raise RequestError(
                f"Unknown setting {unknown[0]!r}; the settings are {', '.join(REQUEST_FIELDS)}.", field=f"settings.{unknown[0]}",
            )
        force = data.get("force", False)
        if not isinstance(force, bool):
            raise RequestError("settings.force must be true or false.", field="settings.force")
        density = data.get("density")
        if density is not None and (
            isinstance(density, bool) or not isinstance(density, (int, float)) or not math.isfinite(density)
            or not 0 < density <= MAX_DENSITY
        ):
            raise RequestError(
                f"settings.density must be waypoints per metre above 0 and at most {MAX_DENSITY:g}.",
                field="settings.density", maximum=MAX_DENSITY,
            )
        repetitions = data.get("repetitions")
        if repetitions is not None and (
            isinstance(repetitions, bool) or not isinstance(repetitions, int) or not 1 <= repetitions <= MAX_REPETITIONS
        ):
            raise RequestError(
                f"settings.repetitions must be a whole number from 1 to {MAX_REPETITIONS}.",
                field="settings.repetitions", maximum=MAX_REPETITIONS,
            )
        return cls(force=force, density=None if density is None else float(density), repetitions=repetitions)

    def to_json(self) -> dict[str, Any]:
        """The settings a request can give, as it would give them."""
        return {"force": self.force, "density": self.density, "repetitions": self.repetitions}


def check(inference: Mapping[str, Any], *, force: bool = False) -> None:
    """Refuse what cannot be simulated: no sizes (MissingDimensionsError), a tool that does not fit (InfeasibleMotionError)."""
    tool, container = inference.get("tool"), inference.get("container")
    for what, obj in (("tool", tool), ("container", container)):
        if not obj or not obj.get("dimensions"):
            raise MissingDimensionsError(
                f"A simulation needs a {what} with a size: name one the knowledge base knows, or give {what}_dimensions.",
                field=what,
            )
    if force:
        return
    for m in inference["motions"]:
        if m["feasible"] is False:
            radius = m["action_radius"]
            c_ext, t_ext = max(container["dimensions"][:2]), max(tool["dimensions"][:2])
            why = "below zero" if radius["upper"] < 0 else f"below the lower radius {radius['lower']:g} m"
            raise InfeasibleMotionError(
                f"The {tool.get('label') or 'tool'} ({t_ext:g} m wide) does not fit the {m.get('label', m['name'])} in the "
                f"{container.get('label') or 'container'} ({c_ext:g} m wide): its upper action radius would be "
                f"({c_ext:g}·{m['parameters']['radius_upper_bound_relative']:g} − {t_ext:g})/2 = {radius['upper']:g} m, "
                f"{why}. Send settings.force = true to run it anyway and see the contacts.",
                motion=m["name"], action_radius=radius, container_extent_m=c_ext, tool_extent_m=t_ext,
            )
