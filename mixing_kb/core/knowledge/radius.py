"""Action radii: how far from the container's axis the tool's centre may move (docs/knowledge.md, section 5)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..models import ActionRadius

__all__ = ["UPPER", "LOWER", "extent", "action_radius", "motion_radius"]

# the motion's parameters, from the ontology, that bound its radius relative to the container's extent
UPPER = "radius_upper_bound_relative"
LOWER = "radius_lower_bound_relative"
RADIUS_DIGITS = 6


def extent(dimensions: Sequence[float]) -> float:
    """The larger horizontal extent (x or y) of a body, in metres."""
    return max(dimensions[0], dimensions[1])


def action_radius(
    container: Sequence[float], tool: Sequence[float] | None, upper_relative: float, lower_relative: float
) -> ActionRadius:
    """upper = (C·r_upper − T)/2, lower = max(0, (C·r_lower − T)/2); no tool (T = 0) gives the nominal radii."""
    c, t = extent(container), 0.0 if tool is None else extent(tool)
    upper = (c * upper_relative - t) / 2
    lower = max(0.0, (c * lower_relative - t) / 2)
    return ActionRadius(upper=round(upper, RADIUS_DIGITS), lower=round(lower, RADIUS_DIGITS))


def motion_radius(
    parameters: Mapping[str, float], container: Sequence[float], tool: Sequence[float] | None
) -> ActionRadius | None:
    """The action radius of a motion with these parameters; None when the motion has no relative bounds."""
    if UPPER not in parameters or LOWER not in parameters:
        return None
    return action_radius(container, tool, parameters[UPPER], parameters[LOWER])
