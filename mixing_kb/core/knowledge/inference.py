"""infer(request) → motions, parameters, action radii, task tree and explanation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import MissingDimensionsError, NoRuleError, ReasonerError, RequestError
from .base import MIX, KnowledgeBase, Term, local_name
from .names import Match

__all__ = ["InferenceRequest", "Engine", "action_radius"]

REASONERS = ("fast", "hermit")
MAX_INGREDIENTS = 50
MAX_NAME = 200
MAX_DIMENSION_M = 10.0
RADIUS_DIGITS = 6


def _name(value: Any, field: str, *, optional: bool = False) -> str | None:
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise RequestError(f"{field!r} must be a string, not {type(value).__name__}.", field=field)
    if not value.strip():
        raise RequestError(f"{field!r} must not be empty.", field=field)
    if len(value) > MAX_NAME:
        raise RequestError(f"{field!r} is longer than {MAX_NAME} characters.", field=field)
    return value


def _dimensions(value: Any, field: str) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise RequestError(f"{field!r} must be a list of three numbers in metres (x, y, z).", field=field)
    if not all(math.isfinite(v) and 0 < v <= MAX_DIMENSION_M for v in value):
        raise RequestError(
            f"{field!r} must hold three sizes greater than 0 and at most {MAX_DIMENSION_M:g} m.", field=field
        )
    return tuple(float(v) for v in value)  # type: ignore[return-value]


@dataclass(frozen=True)
class InferenceRequest:
    """A validated inference request."""

    task: str
    ingredients: tuple[str, ...]
    tool: str | None = None
    container: str | None = None
    tool_dimensions: tuple[float, float, float] | None = None
    container_dimensions: tuple[float, float, float] | None = None
    reasoner: str = "fast"

    FIELDS = ("task", "ingredients", "tool", "container", "tool_dimensions", "container_dimensions", "reasoner")

    @classmethod
    def from_json(cls, data: Any) -> "InferenceRequest":
        """Validate a decoded JSON body; RequestError names the first thing wrong."""
        if not isinstance(data, Mapping):
            raise RequestError("The request body must be a JSON object.")
        unknown = sorted(set(data) - set(cls.FIELDS))
        if unknown:
            raise RequestError(
                f"Unknown field {unknown[0]!r}; the fields are {', '.join(cls.FIELDS)}.", field=unknown[0]
            )
        if "task" not in data:
            raise RequestError("The field 'task' is missing.", field="task")
        if "ingredients" not in data:
            raise RequestError("The field 'ingredients' is missing.", field="ingredients")
        ingredients = data["ingredients"]
        if not isinstance(ingredients, list):
            raise RequestError("'ingredients' must be a list of names.", field="ingredients")
        if not ingredients:
            raise RequestError("'ingredients' must name at least one ingredient.", field="ingredients")
        if len(ingredients) > MAX_INGREDIENTS:
            raise RequestError(f"'ingredients' may name at most {MAX_INGREDIENTS}.", field="ingredients")
        reasoner = data.get("reasoner", "fast")
        if reasoner not in REASONERS:
            raise RequestError(f"'reasoner' must be one of {', '.join(REASONERS)}.", field="reasoner")
        return cls(
            task=_name(data["task"], "task"),  # type: ignore[arg-type]
            ingredients=tuple(_name(i, "ingredients") for i in ingredients),  # type: ignore[misc]
            tool=_name(data.get("tool"), "tool", optional=True),
            container=_name(data.get("container"), "container", optional=True),
            tool_dimensions=_dimensions(data.get("tool_dimensions"), "tool_dimensions"),
            container_dimensions=_dimensions(data.get("container_dimensions"), "container_dimensions"),
            reasoner=reasoner,
        )

    @classmethod
    def of(cls, **kwargs: Any) -> "InferenceRequest":
        """Build and validate from keyword arguments (lists or tuples alike)."""
        data = {k: (list(v) if isinstance(v, tuple) else v) for k, v in kwargs.items() if v is not None}
        return cls.from_json(data)


def action_radius(
    container: tuple[float, float, float], tool: tuple[float, float, float], upper_rel: float, lower_rel: float
) -> tuple[float, float]:
    """Upper and lower action radius of the tool's centre (docs/knowledge.md, section 5)."""
    extent = max(container[0], container[1])
    tool_extent = max(tool[0], tool[1])
    upper = (extent * upper_rel - tool_extent) / 2
    lower = max(0.0, (extent * lower_rel - tool_extent) / 2)
    return round(upper, RADIUS_DIGITS), round(lower, RADIUS_DIGITS)


def _fmt(x: float) -> str:
    return f"{x:.6g}"


class Engine:
    """Answers inference requests from one knowledge base, by the fast path or through HermiT."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb
        self.rules = kb.rules
        self.names = kb.names
        self._reasoner = None

    @property
    def reasoner(self):
        if self._reasoner is None:
            from .reasoner import HermitReasoner

            if self.kb.path is None:
                raise ReasonerError("The HermiT path needs a knowledge base read from a file.")
            self._reasoner = HermitReasoner(self.kb.path, mixing_ns=str(MIX))
        return self._reasoner

    # ------------------------------------------------------------------ steps

    def _object(self, match: Match | None, given, category: str) -> tuple[Term | None, tuple | None, str | None]:
        if match is None:
            return None, given, "request" if given else None
        if given is not None:
            return match.term, given, "request"
        if match.term.dimensions is None:
            raise MissingDimensionsError(
                f"The knowledge base has no default size for the {category} {match.term.label!r}; "
                f"give '{category}_dimensions' or name a more specific {category}.",
                field=f"{category}_dimensions",
            )
        return match.term, match.term.dimensions, "knowledge base"

    def signature(self, ingredients: list[Match]) -> frozenset[str]:
        """The set of ingredient type IRIs among the resolved ingredients."""
        return frozenset(str(MIX[m.term.type]) for m in ingredients if m.term.type)

    def _motions_fast(self, rule) -> list[tuple[str, dict[str, float]]]:
        motion = self.kb.motions[rule.motion]
        parts = motion.parts or (motion.iri,)
        return [(p, dict(self.kb.motions[p].parameters)) for p in parts]

    def _motions_hermit(self, task: str, ingredients: list[Match], rule) -> list[tuple[str, dict[str, float]]]:
        reasoned = self.reasoner.classify(task, [m.term.iri for m in ingredients], rule.iri)
        if not reasoned:
            raise ReasonerError(
                f"HermiT did not classify the motion with rule {rule.name}; the rule's body did not match."
            )
        return [(r.iri, r.parameters) for r in reasoned]

    # ------------------------------------------------------------------ entry point

    def infer(self, request: InferenceRequest) -> dict[str, Any]:
        """The answer to one request, as the API's JSON object."""
        kb = self.kb
        task = self.names["task"].resolve(request.task)
        ingredients = [self.names["ingredient"].resolve(i) for i in request.ingredients]
        tool_match = self.names["tool"].resolve(request.tool) if request.tool else None
        container_match = self.names["container"].resolve(request.container) if request.container else None
        tool, tool_dims, tool_src = self._object(tool_match, request.tool_dimensions, "tool")
        container, cont_dims, cont_src = self._object(container_match, request.container_dimensions, "container")

        signature = self.signature(ingredients)
        sig_names = sorted(local_name(s) for s in signature)
        rule = self.rules.lookup(task.term.iri, signature)
        if rule is None:
            supported = self.rules.supported(task.term.iri)
            raise NoRuleError(
                f"No rule says how to do a {task.term.label} with "
                + " + ".join(kb.ingredient_types[s].label for s in sorted(signature))
                + f"; it is known for {len(supported)} other combinations of ingredient types.",
                task=task.term.iri, signature=sig_names, supported=supported,
            )
        if request.reasoner == "hermit":
            parts = self._motions_hermit(task.term.iri, ingredients, rule)
        else:
            parts = self._motions_fast(rule)

        warnings: list[str] = []
        explanation: list[str] = [
            f"{task.input!r} → {task.term.label} ({task.term.name}, score {task.score:.0f})",
        ]
        for m in ingredients:
            chain = kb.subsumption_chain(m.term.iri, str(MIX[m.term.type]))
            explanation.append(" ⊑ ".join(chain) if len(chain) > 1 else f"{chain[0]} is an ingredient type")
        explanation.append("signature: {" + ", ".join(sig_names) + "}")
        explanation.append(f"rule {rule.name}: {rule.text}")
        head = kb.motions[rule.motion]
        if head.definition:
            explanation.append(head.definition)

        motions_out = []
        for iri, params in parts:
            motion = kb.motions[iri]
            for pname, value in params.items():
                explanation.append(f"{motion.name} ⊑ {pname} value {_fmt(value)}")
            entry: dict[str, Any] = {
                "iri": iri, "name": motion.name, "label": motion.label, "parameters": params,
                "action_radius": None, "feasible": None,
            }
            if cont_dims is not None and tool_dims is not None:
                upper_rel = params.get("radius_upper_bound_relative")
                lower_rel = params.get("radius_lower_bound_relative")
                if upper_rel is not None and lower_rel is not None:
                    upper, lower = action_radius(cont_dims, tool_dims, upper_rel, lower_rel)
                    feasible = upper >= 0 and upper >= lower
                    entry["action_radius"] = {"upper": upper, "lower": lower}
                    entry["feasible"] = feasible
                    ext, text_ext = max(cont_dims[:2]), max(tool_dims[:2])
                    explanation.append(
                        f"{motion.name} radius: upper = ({_fmt(ext)}·{_fmt(upper_rel)} − {_fmt(text_ext)})/2 = "
                        f"{_fmt(upper)} m, lower = max(0, ({_fmt(ext)}·{_fmt(lower_rel)} − {_fmt(text_ext)})/2) = {_fmt(lower)} m"
                    )
                    if not feasible:
                        tool_label = tool.label if tool else "tool"
                        cont_label = container.label if container else "container"
                        why = "below zero" if upper < 0 else f"below the lower radius {_fmt(lower)} m"
                        warnings.append(
                            f"The {tool_label} ({_fmt(text_ext)} m wide) does not fit the {motion.label} in the "
                            f"{cont_label} ({_fmt(ext)} m wide): its upper action radius would be "
                            f"{_fmt(upper)} m, {why}."
                        )
            motions_out.append(entry)
        if cont_dims is None:
            warnings.append("No container was named, so no action radii were computed.")
        elif tool_dims is None:
            warnings.append("No tool was named, so no action radii were computed; the task tree lists the tools that fit.")

        return {
            "task": task.to_dict(),
            "ingredients": [{**m.to_dict(), "type": m.term.type} for m in ingredients],
            "tool": self._object_dict(tool_match, tool, tool_dims, tool_src, request.tool_dimensions),
            "container": self._object_dict(container_match, container, cont_dims, cont_src, request.container_dimensions),
            "signature": sig_names,
            "rule": rule.to_dict(),
            "motion": {"iri": head.iri, "name": head.name, "label": head.label},
            "motions": motions_out,
            "feasible": all(m["feasible"] is not False for m in motions_out),
            "task_tree": self._task_tree(tool, container, cont_dims, motions_out),
            "explanation": explanation,
            "warnings": warnings,
            "reasoner": request.reasoner,
        }

    @staticmethod
    def _object_dict(match, term, dims, source, given) -> dict | None:
        if match is None and given is None:
            return None
        out = match.to_dict() if match else {"input": None, "iri": None, "label": None}
        out["dimensions"] = list(dims) if dims else None
        out["dimensions_source"] = source
        return out

    def _tools_that_fit(self, cont_dims, motions) -> list[str]:
        fitting = []
        for term in self.kb.tools.values():
            if term.dimensions is None:
                continue
            ok = True
            if cont_dims is not None:
                for m in motions:
                    p = m["parameters"]
                    if "radius_upper_bound_relative" in p and "radius_lower_bound_relative" in p:
                        up, lo = action_radius(
                            cont_dims, term.dimensions, p["radius_upper_bound_relative"], p["radius_lower_bound_relative"]
                        )
                        ok = ok and up >= 0 and up >= lo
            if ok:
                fitting.append(term.label)
        return fitting

    def _task_tree(self, tool, container, cont_dims, motions) -> list[dict]:
        steps: list[tuple[str, dict]] = []
        if tool is not None:
            steps.append(("pick up tool", {"tool": tool.label}))
        else:
            steps.append(("pick up tool", {"tool": None, "tools_that_fit": self._tools_that_fit(cont_dims, motions)}))
        cont_label = container.label if container else None
        steps.append(("go to container", {"container": cont_label}))
        steps.append(("hold container", {"container": cont_label, "arm": "the arm not holding the tool"}))
        first = motions[0]
        start = first["action_radius"]["upper"] if first["action_radius"] else None
        steps.append(("move tool to start pose", {"motion": first["name"], "start_radius_m": start}))
        for m in motions:
            steps.append(
                (f"execute {m['name']}", {"motion": m["name"], **m["parameters"], "action_radius": m["action_radius"]})
            )
        steps.append(("put tool down", {"tool": tool.label if tool else None}))
        steps.append(("done", {}))
        return [{"step": i, "action": action, "parameters": params} for i, (action, params) in enumerate(steps, 1)]
