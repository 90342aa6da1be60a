"""One place that turns every error under /api into the JSON error shape."""

from __future__ import annotations

import re

from flask import Flask, jsonify, request
from werkzeug.exceptions import HTTPException, MethodNotAllowed

from ..core.errors import MixingError


def _snake(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


def _is_api() -> bool:
    return request.path == "/api" or request.path.startswith("/api/")


def register_error_handlers(app: Flask) -> None:
    """JSON errors for /api; HTML pages keep Flask's own error pages."""

    @app.errorhandler(MixingError)
    def mixing_error(exc: MixingError):
        if exc.status >= 500 and exc.status != 503:
            app.logger.error("%s: %s", exc.code, exc.message)
        response = jsonify(exc.to_dict())
        response.status_code = exc.status
        retry = exc.fields.get("retry_after_s")
        if isinstance(retry, int | float):
            response.headers["Retry-After"] = str(max(1, int(retry)))
        return response

    @app.errorhandler(HTTPException)
    def http_error(exc: HTTPException):
        if not _is_api():
            return exc
        code = _snake(exc.name)
        message = exc.description or exc.name
        if exc.code == 400 and "JSON" in (message or ""):
            code = "invalid_json"
        error: dict[str, object] = {"code": code, "message": message}
        allowed = sorted(exc.valid_methods) if isinstance(exc, MethodNotAllowed) and exc.valid_methods else None
        if allowed:
            error["allowed"] = allowed
        response = jsonify({"error": error})
        response.status_code = exc.code or 500
        if allowed:
            response.headers["Allow"] = ", ".join(allowed)
        return response

    @app.errorhandler(Exception)
    def unexpected(exc: Exception):
        app.logger.exception("unexpected error")
        if not _is_api():
            return "Internal Server Error", 500
        message = "The server failed on this request; it has been logged."
        return jsonify({"error": {"code": "internal_error", "message": message}}), 500
