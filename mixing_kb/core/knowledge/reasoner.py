"""The HermiT path: owlready2 runs HermiT over asserted individuals and one SWRL rule."""

from __future__ import annotations

import itertools
import shutil
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path

from ..errors import ReasonerError, ReasonerUnavailableError

__all__ = ["HermitReasoner", "ReasonedMotion", "java_available"]

_LOCK = threading.Lock()  # owlready2 keeps global state; one reasoning at a time
_COUNTER = itertools.count()


def java_available() -> str | None:
    """Path of the java executable owlready2 would run, or None."""
    import owlready2

    return shutil.which(owlready2.JAVA_EXE)


@dataclass(frozen=True)
class ReasonedMotion:
    """A motion class the reasoner put the performed motion in, read back from the reasoner's world."""

    iri: str
    name: str
    parameters: dict[str, float]
    inferred: str  # the class HermiT inferred: this motion, or the sequence it is a part of


class HermitReasoner:
    """Classifies a task's motion with HermiT, as the thesis's tool did, one rule at a time."""

    def __init__(self, ontology: str | Path, *, mixing_ns: str, memory_mb: int = 1000) -> None:
        self.ontology = Path(ontology)
        self.mixing_ns = mixing_ns
        self.memory_mb = memory_mb

    def _world(self):
        import owlready2

        world = owlready2.World()
        onto = world.get_ontology(self.ontology.resolve().as_uri()).load()
        return owlready2, world, onto

    def classify(self, task: str, ingredients: list[str], rule: str | None) -> list[ReasonedMotion]:
        """Assert a task of class task with one individual per ingredient class, keep only the
        given rule (all rules when None), run HermiT, and return the performed motion's most
        specific motion classes, each expanded into its parts with their parameters."""
        if java_available() is None:
            raise ReasonerUnavailableError(
                "The HermiT reasoner needs a Java runtime and none was found (no 'java' on PATH); "
                "install one (for example Debian's default-jre-headless) or leave out \"reasoner\" "
                "to use the fast path, which gives the same answers."
            )
        with _LOCK:
            owlready2, world, onto = self._world()
            try:
                return self._classify(owlready2, world, onto, task, ingredients, rule)
            except (owlready2.OwlReadyJavaError, subprocess.SubprocessError, OSError) as exc:
                raise ReasonerError(f"HermiT failed: {str(exc).strip().splitlines()[-1][:300]}") from exc
            except owlready2.OwlReadyInconsistentOntologyError as exc:
                raise ReasonerError("HermiT found the asserted task inconsistent with the ontology.") from exc
            finally:
                world.close()

    def _classify(self, owlready2, world, onto, task, ingredients, rule):
        if rule is not None:
            for imp in list(world.rules()):
                if imp.iri != rule:
                    owlready2.destroy_entity(imp)
        mixing = onto.get_namespace(self.mixing_ns)
        n = next(_COUNTER)
        with onto:
            task_cls = world[task]
            if task_cls is None:
                raise ReasonerError(f"The reasoner's world has no class {task}.")
            individual = task_cls(f"request_task_{n}")
            motion = mixing.Motion(f"request_motion_{n}")
            for i, iri in enumerate(ingredients):
                cls = world[iri]
                if cls is None:
                    raise ReasonerError(f"The reasoner's world has no class {iri}.")
                individual.hasIngredient.append(cls(f"request_ingredient_{n}_{i}"))
            individual.performMotion = [motion]
        owlready2.reasoning.JAVA_MEMORY = self.memory_mb
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
        classes = [c for c in motion.is_a if isinstance(c, owlready2.ThingClass) and c is not mixing.Motion]
        specific = [c for c in classes if not any(o is not c and issubclass(o, c) for o in classes)]
        out: list[ReasonedMotion] = []
        for cls in sorted(specific, key=lambda c: c.iri):
            parts = self._parts(owlready2, cls, mixing)
            out.extend(self._reasoned(owlready2, p, mixing, cls.iri) for p in (parts or [cls]))
        return out

    @staticmethod
    def _parts(owlready2, cls, mixing) -> list:
        """The motions of a compound motion's equivalent ``hasMotion some (A and followedBy some B)``."""
        def conjuncts(expr):
            return list(expr.Classes) if isinstance(expr, owlready2.And) else [expr]

        def some(expr, prop):
            for c in conjuncts(expr):
                if isinstance(c, owlready2.Restriction) and c.property is prop and c.type == owlready2.SOME:
                    return c.value
            return None

        for eq in cls.equivalent_to:
            step = some(eq, mixing.hasMotion)
            parts: list = []
            while step is not None:
                parts.extend(c for c in conjuncts(step) if isinstance(c, owlready2.ThingClass))
                step = some(step, mixing.followedBy)
            if parts:
                return parts
        return []

    @staticmethod
    def _reasoned(owlready2, cls, mixing, inferred: str) -> ReasonedMotion:
        params: dict[str, float] = {}
        parameter = mixing.motion_parameters
        for sup in reversed(list(cls.mro())):
            for expr in getattr(sup, "is_a", []):
                stack = list(expr.Classes) if isinstance(expr, owlready2.And) else [expr]
                for r in stack:
                    if (
                        isinstance(r, owlready2.Restriction)
                        and r.type == owlready2.VALUE
                        and parameter in getattr(r.property, "is_a", [])
                    ):
                        params[r.property.name] = float(r.value)
        return ReasonedMotion(iri=cls.iri, name=cls.name, parameters=params, inferred=inferred)
