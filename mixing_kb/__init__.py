"""Plain-Python core of the mixing knowledge base; knows nothing of Flask.

    >>> from mixing_kb import infer
    >>> infer(task="stir", ingredients=["milk", "flour"], tool="whisk", container="pot")["motions"][0]["name"]
    'WhirlstormMotion'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from .core import errors
from .core.cache import Cache
from .core.errors import MixingError
from .core.knowledge import DEFAULT_ONTOLOGY, Engine, InferenceRequest, KnowledgeBase

__all__ = ["infer", "engine", "Engine", "InferenceRequest", "KnowledgeBase", "MixingError", "errors"]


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
) -> dict[str, Any]:
    """Which motions, parameters and action radii a task with these ingredients needs."""
    request = InferenceRequest.of(
        task=task, ingredients=list(ingredients), tool=tool, container=container,
        tool_dimensions=list(tool_dimensions) if tool_dimensions is not None else None,
        container_dimensions=list(container_dimensions) if container_dimensions is not None else None,
        reasoner=reasoner,
    )
    return engine(ontology).infer(request)
