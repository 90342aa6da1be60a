"""The HTML blueprint: the page, and the front-end packages installed from npm."""

from __future__ import annotations

from pathlib import Path

from flask import Blueprint, abort, render_template, send_from_directory

bp = Blueprint("pages", __name__)

NODE_MODULES = Path(__file__).resolve().parents[2] / "node_modules"
# Only these npm packages are served, and only from their own folders.
VENDOR = {"vis-network"}


@bp.get("/")
def index():
    return render_template("index.html")


@bp.get("/vendor/<package>/<path:filename>")
def vendor(package: str, filename: str):
    if package not in VENDOR:
        abort(404)
    folder = NODE_MODULES / package
    if not folder.is_dir():
        abort(404, description=f"The front-end package {package} is not installed: run npm ci.")
    return send_from_directory(folder, filename, max_age=86400)
