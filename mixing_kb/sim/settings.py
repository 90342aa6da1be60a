"""What a simulation is asked to do: its settings, read from a request, and the checks before a run (no pybullet)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mixing_kb.core.errors import InfeasibleMotionError, MissingDimensionsError
from mixing_kb.core.knowledge.radius import UPPER, extent
from mixing_kb.core.models import MAX_DENSITY, MAX_REPETITIONS, Inference, ObjectMatch, SimulationSettings, parse

__all__ = ["MAX_DENSITY", "MAX_REPETITIONS", "Settings", "Sized", "check"]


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
    def of(cls, requested: SimulationSettings | None) -> Settings:
        """The settings of a validated request's "settings" (None: the defaults)."""
        return cls(**requested.model_dump()) if requested is not None else cls()

    @classmethod
    def from_json(cls, data: Any) -> Settings:
        """The request's "settings" object; RequestError names the first thing wrong."""
        return cls.of(None if data is None else parse(SimulationSettings, data, at=("settings",)))

    def to_json(self) -> dict[str, Any]:
        """The settings a request can give, as it would give them."""
        return {name: getattr(self, name) for name in SimulationSettings.model_fields}


@dataclass(frozen=True)
class Sized:
    """The tool or the container of a run, with the size check() made sure it has."""

    name: str | None
    label: str | None
    dimensions: tuple[float, ...]  # x, y, z in metres


def _sized(what: str, obj: ObjectMatch | None) -> Sized:
    if obj is None or not obj.dimensions:
        raise MissingDimensionsError(
            f"A simulation needs a {what} with a size: name one the knowledge base knows, "
            f"or give {what}_dimensions.",
            field=what,
        )
    return Sized(obj.name, obj.label, tuple(obj.dimensions))


def check(inference: Inference, *, force: bool = False) -> tuple[Sized, Sized]:
    """The tool and container with their sizes; raises when one has no size or the tool does not fit."""
    tool, container = _sized("tool", inference.tool), _sized("container", inference.container)
    if force:
        return tool, container
    for m in inference.motions:
        radius = m.action_radius
        if m.feasible is False and radius is not None:  # feasible is None exactly when there is no radius
            c_ext, t_ext = extent(container.dimensions), extent(tool.dimensions)
            why = "below zero" if radius.upper < 0 else f"below the lower radius {radius.lower:g} m"
            raise InfeasibleMotionError(
                f"The {tool.label or 'tool'} ({t_ext:g} m wide) does not fit the {m.label} in the "
                f"{container.label or 'container'} ({c_ext:g} m wide): its upper action radius would be "
                f"({c_ext:g}·{m.parameters[UPPER]:g} − {t_ext:g})/2 = {radius.upper:g} m, "
                f"{why}. Send settings.force = true to run it anyway and see the contacts.",
                motion=m.name, action_radius=radius.model_dump(), container_extent_m=c_ext, tool_extent_m=t_ext,
            )
    return tool, container
