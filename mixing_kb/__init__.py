"""Plain-Python core of the mixing knowledge base; knows nothing of Flask.

    >>> from mixing_kb import infer
    >>> answer = infer(task="stir", ingredients=["milk", "flour"], tool="whisk", container="pot")
    >>> answer.motions[0].name, answer.motions[0].action_radius.upper
    ('WhirlstormMotion', 0.0745)
    >>> answer.model_dump(mode="json")["rule"]["name"]  # the API's JSON
    'StirLiquidPowder'
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .core import errors
from .core.cache import Cache
from .core.errors import MixingError
from .core.knowledge import DEFAULT_ONTOLOGY, Engine, Inference, InferenceRequest, KnowledgeBase

__all__ = ["infer", "engine", "Engine", "Inference", "InferenceRequest", "KnowledgeBase", "MixingError", "errors"]


_ENGINES: Cache[Path, Engine] = Cache(4)


def engine(ontology: str | Path = DEFAULT_ONTOLOGY) -> Engine:
    """The inference engine of an ontology file, built once per file."""
    path = Path(ontology)
    return _ENGINES.get_or_build(path, lambda: Engine(KnowledgeBase.from_file(path)))


def infer(
    *,
    task: str,
    ingredients: Sequence[str],
    tool: str | None = None,
    container: str | None = None,
    tool_dimensions: Sequence[float] | None = None,
    container_dimensions: Sequence[float] | None = None,
    reasoner: str = "fast",
    ontology: str | Path = DEFAULT_ONTOLOGY,
) -> Inference:
    """Which motions, parameters and action radii a task with these ingredients needs; RequestError if malformed."""
    request = InferenceRequest.of(
        task=task, ingredients=ingredients, tool=tool, container=container, tool_dimensions=tool_dimensions,
        container_dimensions=container_dimensions, reasoner=reasoner,
    )
    return engine(ontology).infer(request)
