"""The mixing knowledge base: ontology reading, name resolution, rules, inference."""

from .base import DEFAULT_ONTOLOGY, KnowledgeBase, Motion, Term
from .inference import Engine, InferenceRequest, action_radius
from .names import Match, NameResolver
from .rules import Rule, RuleTable

__all__ = [
    "DEFAULT_ONTOLOGY", "KnowledgeBase", "Motion", "Term", "Engine", "InferenceRequest",
    "action_radius", "Match", "NameResolver", "Rule", "RuleTable",
]
