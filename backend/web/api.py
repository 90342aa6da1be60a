"""The /api blueprint: thin views over the backend."""

from __future__ import annotations

from flask import Blueprint, current_app, jsonify, request

from ..errors import RequestError
from ..knowledge import InferenceRequest
from .openapi import openapi_document

bp = Blueprint("api", __name__, url_prefix="/api")


def _engine():
    return current_app.extensions["mixing_engine"]


def _json_body():
    if not request.get_data(cache=True):
        raise RequestError("The request body is empty; send a JSON object.")
    return request.get_json(force=True)


@bp.post("/infer")
def infer():
    return jsonify(_engine().infer(InferenceRequest.from_json(_json_body())))


@bp.get("/vocabulary")
def vocabulary():
    return jsonify(_engine().kb.vocabulary())


@bp.get("/openapi.json")
def openapi():
    return jsonify(openapi_document())
