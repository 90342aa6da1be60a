"""The ontology's SWRL rules, compiled into a lookup from (task, signature) to exactly one rule."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from itertools import combinations
from typing import Any, Protocol

from rdflib import Graph, Namespace, URIRef
from rdflib.collection import Collection
from rdflib.namespace import DCTERMS, RDF, RDFS

from .. import namespaces
from ..errors import KnowledgeBaseError
from ..namespaces import local_name

__all__ = ["Rule", "RuleTable", "SWRL"]

SWRL = Namespace(namespaces.SWRL)
_HAS_INGREDIENT = namespaces.MIX + "hasIngredient"
_PERFORM_MOTION = namespaces.MIX + "performMotion"


class _KnowledgeBase(Protocol):
    """The parts of a knowledge base (base.KnowledgeBase) that the rules read."""

    # read-only, so that a KnowledgeBase's dicts match these Mappings
    @property
    def graph(self) -> Graph: ...
    @property
    def tasks(self) -> Mapping[str, Any]: ...
    @property
    def motions(self) -> Mapping[str, Any]: ...
    @property
    def ingredient_types(self) -> Mapping[str, Any]: ...
    @property
    def ingredient_groups(self) -> Mapping[str, set[str]]: ...

    def is_subclass(self, node: URIRef, ancestor: URIRef) -> bool: ...


@dataclass(frozen=True)
class Atom:
    predicate: str
    arguments: tuple[str, ...]

    def __str__(self) -> str:
        return f"{local_name(self.predicate)}(" + ", ".join(f"?{a}" for a in self.arguments) + ")"


@dataclass(frozen=True)
class Rule:
    """One SWRL rule read as: task class, ingredient classes, resulting motion class."""

    iri: str
    name: str
    body: tuple[Atom, ...]
    head: tuple[Atom, ...]
    task: str
    ingredient_classes: tuple[str, ...]
    motion: str
    source: tuple[str, ...] = ()
    comment: str | None = None

    @cached_property
    def text(self) -> str:
        """The rule in Protégé's syntax."""
        return " ^ ".join(map(str, self.body)) + " -> " + " ^ ".join(map(str, self.head))

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"iri": self.iri, "name": self.name, "text": self.text}
        if self.source:
            out["source"] = list(self.source)
        if self.comment:
            out["comment"] = self.comment
        return out


def _variable(node) -> str:
    return local_name(node)


def _atoms(kb: _KnowledgeBase, head) -> tuple[Atom, ...]:
    g = kb.graph
    atoms = []
    for node in Collection(g, head):
        kind = g.value(node, RDF.type)
        if kind == SWRL.ClassAtom:
            atoms.append(Atom(str(g.value(node, SWRL.classPredicate)), (_variable(g.value(node, SWRL.argument1)),)))
        elif kind == SWRL.IndividualPropertyAtom:
            atoms.append(
                Atom(
                    str(g.value(node, SWRL.propertyPredicate)),
                    (_variable(g.value(node, SWRL.argument1)), _variable(g.value(node, SWRL.argument2))),
                )
            )
        else:
            raise KnowledgeBaseError(f"A rule uses a SWRL atom of kind {kind}, which is not supported.")
    return tuple(atoms)


def _read_rule(kb: _KnowledgeBase, node: URIRef) -> Rule:
    g = kb.graph
    name = str(g.value(node, RDFS.label) or local_name(node))
    body_list, head_list = g.value(node, SWRL.body), g.value(node, SWRL.head)
    if body_list is None or head_list is None:
        raise KnowledgeBaseError(f"Rule {name} has no body or no head.")
    body, head = _atoms(kb, body_list), _atoms(kb, head_list)
    classes = {a.arguments[0]: a.predicate for a in body if len(a.arguments) == 1}
    tasks = [v for v, c in classes.items() if c in kb.tasks]
    if len(tasks) != 1:
        raise KnowledgeBaseError(f"Rule {name} must name exactly one task class, not {len(tasks)}.")
    task_var = tasks[0]
    links = {a.arguments[1] for a in body if a.predicate == _HAS_INGREDIENT and a.arguments[0] == task_var}
    motions = {a.arguments[1] for a in body if a.predicate == _PERFORM_MOTION and a.arguments[0] == task_var}
    ingredient_vars = {v for v, c in classes.items() if c in kb.ingredient_groups or c in kb.ingredient_types}
    if not links or ingredient_vars != links:
        raise KnowledgeBaseError(
            f"Rule {name}: every ingredient atom must be linked to the task by hasIngredient "
            f"(linked: {sorted(links)}, ingredient atoms: {sorted(ingredient_vars)})."
        )
    heads = [a for a in head if len(a.arguments) == 1 and a.arguments[0] in motions and a.predicate in kb.motions]
    if len(motions) != 1 or len(heads) != 1 or len(head) != 1:
        raise KnowledgeBaseError(f"Rule {name} must conclude exactly one motion class for its performed motion.")
    comments = [str(c) for c in g.objects(node, RDFS.comment)]
    return Rule(
        iri=str(node), name=name, body=body, head=head, task=classes[task_var],
        ingredient_classes=tuple(sorted({classes[v] for v in links})), motion=heads[0].predicate,
        source=tuple(sorted(str(s) for s in g.objects(node, DCTERMS.source))),
        comment=comments[0] if comments else None,
    )


class RuleTable:
    """The rules compiled into a dict: (task IRI, frozenset of type IRIs) → the one rule that applies.

    A rule applies to a signature when its ingredient atoms cover it exactly: each atom on an
    ingredient type needs that type in the signature, each atom on a broader class (Ingredient)
    needs at least one type under it, and every type of the signature is named by some atom.
    Of several that apply, one naming only types beats one with broader atoms; a tie is an error
    of the knowledge base, found when it loads.
    """

    def __init__(self, rules: list[Rule], kb: _KnowledgeBase) -> None:
        self.rules = {r.iri: r for r in rules}
        self.types = list(kb.ingredient_types)
        self.table: dict[tuple[str, frozenset[str]], Rule] = {}
        for task in kb.tasks:
            for size in range(1, len(self.types) + 1):
                for combo in combinations(self.types, size):
                    signature = frozenset(combo)
                    rule = self._select(kb, task, signature)
                    if rule is not None:
                        self.table[(task, signature)] = rule

    @classmethod
    def from_knowledge_base(cls, kb: _KnowledgeBase) -> RuleTable:
        nodes = sorted(n for n in kb.graph.subjects(RDF.type, SWRL.Imp) if isinstance(n, URIRef))
        if not nodes:
            raise KnowledgeBaseError("The ontology holds no SWRL rules.")
        return cls([_read_rule(kb, n) for n in nodes], kb)

    @staticmethod
    def _cover(kb: _KnowledgeBase, cls: str) -> set[str]:
        if cls in kb.ingredient_types:
            return {cls}
        return {t for t in kb.ingredient_types if kb.is_subclass(URIRef(t), URIRef(cls))}

    def _select(self, kb: _KnowledgeBase, task: str, signature: frozenset[str]) -> Rule | None:
        ranked = []
        for rule in self.rules.values():
            if not kb.is_subclass(URIRef(task), URIRef(rule.task)):
                continue
            covers = [self._cover(kb, c) for c in rule.ingredient_classes]
            if not all(cover & signature for cover in covers):
                continue
            if not signature <= set().union(*covers):
                continue
            broad = sum(1 for c in rule.ingredient_classes if c not in kb.ingredient_types)
            # Fewer broad atoms first, then a rule made for this very task before one for its superclass.
            ranked.append(((broad, rule.task != task), rule))
        if not ranked:
            return None
        ranked.sort(key=lambda item: item[0])
        if len(ranked) > 1 and ranked[0][0] == ranked[1][0] and ranked[0][1].motion != ranked[1][1].motion:
            raise KnowledgeBaseError(
                f"Rules {ranked[0][1].name} and {ranked[1][1].name} both apply to {local_name(task)} "
                f"with {sorted(local_name(t) for t in signature)} and disagree."
            )
        return ranked[0][1]

    def lookup(self, task: str, signature: frozenset[str]) -> Rule | None:
        """The rule that applies to the task with these ingredient types, or None."""
        return self.table.get((task, signature))

    def supported(self, task: str) -> list[list[str]]:
        """The signatures (as lists of type names) that have a rule for the task."""
        sigs = [sig for (t, sig) in self.table if t == task]
        return sorted(
            (sorted(local_name(s) for s in sig) for sig in sigs), key=lambda s: (len(s), s)
        )
