"""The /api blueprint: thin views over the backend."""

from __future__ import annotations

import json

from flask import Blueprint, current_app, jsonify, request

from ..errors import InvalidJSONError, RequestError
from ..knowledge import InferenceRequest
from .openapi import openapi_document

bp = Blueprint("api", __name__, url_prefix="/api")


def _engine():
    return current_app.extensions["mixing_engine"]


def _json_body():
    raw = request.get_data(cache=True)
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


@bp.post("/infer")
def infer():
    return jsonify(_engine().infer(InferenceRequest.from_json(_json_body())))


@bp.get("/vocabulary")
def vocabulary():
    return jsonify(_engine().kb.vocabulary())


@bp.get("/openapi.json")
def openapi():
    return jsonify(openapi_document())
