"""The only Flask-aware part of the backend: blueprints and the JSON error handler."""

from .api import bp as api_bp
from .errors import register_error_handlers
from .pages import bp as pages_bp

__all__ = ["api_bp", "pages_bp", "register_error_handlers"]
