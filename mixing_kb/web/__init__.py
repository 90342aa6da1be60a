"""The web layer: the Flask app factory, its blueprints, the JSON error handlers and the CLI."""

from .app import create_app

__all__ = ["create_app"]
