"""The inference blueprint: /api/infer and /api/vocabulary."""

from __future__ import annotations

from flask import Blueprint, current_app, jsonify

from ..core.models import InferenceRequest
from .inputs import body

bp = Blueprint("inference", __name__, url_prefix="/api")


def engine():
    """The app's inference engine."""
    return current_app.extensions["mixing_engine"]


@bp.post("/infer")
def infer():
    hermit = current_app.extensions["admission"]["hermit"]
    return jsonify(engine().infer(body(InferenceRequest), admission=hermit).model_dump(mode="json"))


@bp.get("/vocabulary")
def vocabulary():
    return jsonify(engine().kb.vocabulary())
