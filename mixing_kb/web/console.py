"""The mixing-kb console script: serve (gunicorn, mixing_kb.web.server), infer, simulate and Flask's own commands."""

from __future__ import annotations

import click
from flask.cli import FlaskGroup

from .app import create_app

__all__ = ["main", "serve_command"]


@click.command("serve")
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--port", default=5000, type=int, show_default=True)
@click.option("--workers", default=2, type=int, show_default=True, help="gunicorn worker processes, one per core.")
@click.option("--threads", default=8, type=int, show_default=True, help="Threads per worker.")
@click.option("--header-timeout", type=float, default=None, metavar="SECONDS",
              help="Time a request has to send its headers  [default: HEADER_TIMEOUT_S, 10].")
@click.option("--body-timeout", type=float, default=None, metavar="SECONDS",
              help="Time a request has to send its body, plus 1 s per BODY_MIN_BYTES_S  [default: BODY_TIMEOUT_S, 10].")
def serve_command(host: str, port: int, workers: int, threads: int,
                  header_timeout: float | None, body_timeout: float | None) -> None:
    """Serve the app with gunicorn, each request read whole before a thread runs it; MIXING_* variables configure it."""
    from .server import serve

    serve(create_app, host=host, port=port, workers=workers, threads=threads,
          header_timeout_s=header_timeout, body_timeout_s=body_timeout)


def main() -> None:
    """The mixing-kb console script: serve, infer, simulate and Flask's own commands."""
    group = FlaskGroup(create_app=lambda: create_app(), help="The mixing knowledge base and its web app.")
    group.add_command(serve_command)
    group.main(prog_name="mixing-kb")


if __name__ == "__main__":
    main()
