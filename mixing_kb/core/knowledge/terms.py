"""The named classes of the knowledge base: Term (what a request may name) and Motion."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Term", "Motion"]


@dataclass(frozen=True)
class Term:
    """A named class of the knowledge base that a request may name."""

    iri: str
    name: str
    label: str
    kind: str
    synonyms: tuple[str, ...] = ()
    verb_forms: tuple[str, ...] = ()
    type: str | None = None
    dimensions: tuple[float, float, float] | None = None
    comment: str | None = None
    parents: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"iri": self.iri, "name": self.name, "label": self.label}
        if self.synonyms:
            out["synonyms"] = list(self.synonyms)
        if self.verb_forms:
            out["verb_forms"] = list(self.verb_forms)
        if self.type is not None:
            out["type"] = self.type
        if self.kind in ("tool", "container"):
            out["dimensions"] = list(self.dimensions) if self.dimensions else None
        return out


@dataclass(frozen=True)
class Motion:
    """A motion class: its parameters, and its parts in order when it is a sequence."""

    iri: str
    name: str
    label: str
    parameters: dict[str, float] = field(default_factory=dict)
    parts: tuple[str, ...] = ()
    definition: str | None = None
