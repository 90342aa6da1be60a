"""The entry point the README uses: `flask --app app run`."""

from mixing_kb.web import create_app

__all__ = ["create_app"]
