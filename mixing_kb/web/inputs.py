"""Reading a request: its JSON body, within a size limit, and its query string, into the core's models."""

from __future__ import annotations

import json
from typing import Any, TypeVar

from flask import current_app, request
from pydantic import BaseModel

from ..core.errors import InvalidJSONError, RequestError, UploadTooLargeError
from ..core.models import parse

Model = TypeVar("Model", bound=BaseModel)


def size(limit: int) -> str:
    """A byte count as people say it: 1 MB, 64 KB, 100 bytes."""
    if limit >= 2**20:
        return f"{limit / 2**20:.3g} MB"
    return f"{limit / 1024:.3g} KB" if limit >= 1024 else f"{limit} bytes"


def _body_too_large(limit: int) -> UploadTooLargeError:
    return UploadTooLargeError(f"The request body is larger than the limit of {size(limit)} for JSON requests.",
                               limit_bytes=limit)


def json_body() -> Any:
    """The decoded JSON body; InvalidJSONError, RequestError or UploadTooLargeError say what is wrong with it."""
    # every JSON request here is small; 100 MB of JSON would become gigabytes of Python objects
    limit = current_app.config["MAX_JSON_BYTES"]
    if (request.content_length or 0) > limit:
        raise _body_too_large(limit)
    raw = request.stream.read(limit + 1)
    if len(raw) > limit:
        raise _body_too_large(limit)
    if not raw.strip():
        raise RequestError("The request body is empty; send a JSON object.")
    try:
        return json.loads(raw)
    except UnicodeDecodeError as exc:
        raise InvalidJSONError("The request body is not UTF-8 text.") from exc
    except json.JSONDecodeError as exc:
        raise InvalidJSONError(
            f"The request body is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}."
        ) from exc
    except RecursionError as exc:
        raise InvalidJSONError("The request body nests too deeply to be read.") from exc


def body(model: type[Model], **context: Any) -> Model:
    """The JSON body validated as model."""
    return parse(model, json_body(), context=context or None)


def query(model: type[Model]) -> Model:
    """The query string validated as model; of a repeated parameter the first value counts."""
    return parse(model, request.args.to_dict(), noun="query parameter")
