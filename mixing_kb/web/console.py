"""The mixing-kb console script: serve (gunicorn), infer, simulate and Flask's own commands."""

from __future__ import annotations

import click
from flask.cli import FlaskGroup

from .app import create_app

__all__ = ["main", "serve_command"]


@click.command("serve")
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--port", default=5000, type=int, show_default=True)
@click.option("--workers", default=2, type=int, show_default=True, help="gunicorn worker processes.")
@click.option("--threads", default=4, type=int, show_default=True, help="Threads per worker.")
def serve_command(host: str, port: int, workers: int, threads: int) -> None:
    """Serve the app with gunicorn (gthread workers); MIXING_* variables configure it."""
    from gunicorn.app.base import BaseApplication

    class _Server(BaseApplication):
        def load_config(self) -> None:
            self.cfg.set("bind", f"{host}:{port}")
            self.cfg.set("workers", workers)
            self.cfg.set("worker_class", "gthread")
            self.cfg.set("threads", threads)

        def load(self):
            return create_app()

    _Server().run()


def main() -> None:
    """The mixing-kb console script: serve, infer, simulate and Flask's own commands."""
    group = FlaskGroup(create_app=lambda: create_app(), help="The mixing knowledge base and its web app.")
    group.add_command(serve_command)
    group.main(prog_name="mixing-kb")
