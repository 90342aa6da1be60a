"""The HTML blueprint."""

from __future__ import annotations

from flask import Blueprint, current_app, render_template

bp = Blueprint("pages", __name__)


@bp.get("/")
def index():
    engine = current_app.extensions["mixing_engine"]
    return render_template("index.html", vocabulary=engine.kb.vocabulary())
