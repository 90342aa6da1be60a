"""One place that turns every error under /api into the JSON error shape."""

from __future__ import annotations

import math
import re
from typing import Any

from flask import Flask, Response, jsonify, request
from werkzeug.exceptions import HTTPException, MethodNotAllowed

from ..core.errors import MixingError

_SURROGATES = re.compile("[\ud800-\udfff]")
# The answer when even a cleaned error cannot be written: fixed bytes, nothing left to fail.
_LAST_RESORT = b'{"error": {"code": "internal_error", "message": "The server failed to describe its error."}}\n'


def _snake(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


def is_api() -> bool:
    """Whether the request is one of the JSON API's, under /api."""
    return request.path == "/api" or request.path.startswith("/api/")


def _clean(value: Any, depth: int = 0) -> Any:
    """value as JSON can carry it: text without lone surrogates, finite numbers, short integers, plain containers."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, str):
        return _SURROGATES.sub("\ufffd", value)
    if isinstance(value, int):
        return value if value.bit_length() <= 256 else "a number too long to show"
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if depth > 20:
        return "…"
    if isinstance(value, dict):
        return {_clean(str(k)): _clean(v, depth + 1) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [_clean(v, depth + 1) for v in value]
    try:
        return _clean(str(value))
    except Exception:  # noqa: BLE001 - a field whose str() fails is shown by its type alone
        return type(value).__name__


def error_response(error: dict[str, Any], status: int) -> Response:
    """The JSON error {"error": error} with status; a field that cannot be written is cleaned, never a new failure."""
    try:
        response = jsonify({"error": _clean(error)})
    except Exception:  # noqa: BLE001 - the error path itself must not fail
        response = Response(_LAST_RESORT, mimetype="application/json")
    response.status_code = status
    return response


def register_error_handlers(app: Flask) -> None:
    """JSON errors for /api; HTML pages keep Flask's own error pages."""

    @app.errorhandler(MixingError)
    def mixing_error(exc: MixingError):
        if exc.status >= 500 and exc.status != 503:
            app.logger.error("%s: %s", exc.code, exc.message)
        response = error_response(exc.to_dict()["error"], exc.status)
        retry = exc.fields.get("retry_after_s")
        if isinstance(retry, int | float) and abs(retry) < 1e9:  # NaN, infinities and huge numbers are not
            response.headers["Retry-After"] = str(max(1, int(retry)))
        return response

    @app.errorhandler(HTTPException)
    def http_error(exc: HTTPException):
        if not is_api():
            return exc
        code = _snake(exc.name)
        message = exc.description or exc.name
        if exc.code == 400 and "JSON" in (message or ""):
            code = "invalid_json"
        error: dict[str, object] = {"code": code, "message": message}
        allowed = sorted(exc.valid_methods) if isinstance(exc, MethodNotAllowed) and exc.valid_methods else None
        if allowed:
            error["allowed"] = allowed
        response = error_response(error, exc.code or 500)
        if allowed:
            response.headers["Allow"] = ", ".join(allowed)
        return response

    @app.errorhandler(Exception)
    def unexpected(exc: Exception):
        app.logger.exception("unexpected error")
        if not is_api():
            return "Internal Server Error", 500
        message = "The server failed on this request; it has been logged."
        return error_response({"code": "internal_error", "message": message}, 500)
