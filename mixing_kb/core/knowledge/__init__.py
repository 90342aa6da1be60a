"""The mixing knowledge base: ontology reading, name resolution, rules, inference."""

from ..models import Inference, InferenceRequest, MotionEntry
from .base import DEFAULT_ONTOLOGY, KnowledgeBase, Motion, Term
from .inference import Engine
from .names import Match, NameResolver
from .radius import action_radius, motion_radius
from .rules import Rule, RuleTable

__all__ = [
    "DEFAULT_ONTOLOGY", "KnowledgeBase", "Motion", "Term", "Engine", "Inference", "InferenceRequest", "MotionEntry",
    "action_radius", "motion_radius", "Match", "NameResolver", "Rule", "RuleTable",
]
