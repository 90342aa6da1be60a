"""The one exception tree of the backend; every library error is translated into it here or at its call.

    MixingError                      base; carries an HTTP-style status, a snake_case code and fields
    ├── RequestError                 the request itself is malformed (400 invalid_request)
    │   └── InvalidJSONError         the body is not JSON at all (400 invalid_json)
    ├── NameError_                   a name was not resolved (422)
    │   ├── UnknownNameError         nothing close enough (unknown_name, with suggestions)
    │   └── AmbiguousNameError       two things equally close (ambiguous_name, with suggestions)
    ├── MissingDimensionsError       a tool or container has no default size and none was given (422)
    ├── NoRuleError                  no rule covers the task's ingredient types (422 no_rule, with supported)
    ├── ReasonerError                the OWL reasoner failed on a request (500 reasoner_failed)
    │   └── ReasonerUnavailableError no Java runtime for HermiT (503 reasoner_unavailable)
    └── KnowledgeBaseError           the ontology file cannot serve as a knowledge base (500 knowledge_base_invalid)

Every error turns into ``{"error": {"code", "message", ...fields}}`` through ``to_dict``.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "MixingError",
    "RequestError",
    "InvalidJSONError",
    "NameError_",
    "UnknownNameError",
    "AmbiguousNameError",
    "MissingDimensionsError",
    "NoRuleError",
    "ReasonerError",
    "ReasonerUnavailableError",
    "KnowledgeBaseError",
]


class MixingError(Exception):
    """Base of every error the backend raises on purpose."""

    status = 500
    code = "internal_error"

    def __init__(self, message: str, **fields: Any) -> None:
        super().__init__(message)
        self.message = message
        self.fields = fields

    def to_dict(self) -> dict[str, Any]:
        return {"error": {"code": self.code, "message": self.message, **self.fields}}


class RequestError(MixingError):
    """The request is malformed: a missing field, a wrong type, an unknown option."""

    status = 400
    code = "invalid_request"


class InvalidJSONError(RequestError):
    """The body could not be decoded as JSON."""

    code = "invalid_json"


class NameError_(MixingError):
    """A name in the request did not resolve to one thing of the knowledge base."""

    status = 422
    code = "unresolved_name"


class UnknownNameError(NameError_):
    """Nothing in the category is close enough to the name."""

    code = "unknown_name"


class AmbiguousNameError(NameError_):
    """Two different things are equally close to the name."""

    code = "ambiguous_name"


class MissingDimensionsError(MixingError):
    """A tool or container has no default dimensions and the request gave none."""

    status = 422
    code = "missing_dimensions"


class NoRuleError(MixingError):
    """No rule of the knowledge base covers the task's signature."""

    status = 422
    code = "no_rule"


class ReasonerError(MixingError):
    """The OWL reasoner failed or gave an answer that cannot be read."""

    status = 500
    code = "reasoner_failed"


class ReasonerUnavailableError(ReasonerError):
    """The reasoner cannot run here, usually because no Java runtime is installed."""

    status = 503
    code = "reasoner_unavailable"


class KnowledgeBaseError(MixingError):
    """The ontology file is missing something the knowledge base needs, or contradicts itself."""

    status = 500
    code = "knowledge_base_invalid"
