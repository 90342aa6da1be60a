"""The Flask application: create_app(test_config=None), blueprints, error handlers, CLI commands."""

from __future__ import annotations

import json
import os
import secrets
from pathlib import Path

import click
from flask import Flask
from flask.cli import with_appcontext

import backend
from backend.errors import MixingError
from backend.knowledge import DEFAULT_ONTOLOGY, InferenceRequest
from backend.ontologies.sparql import SparqlRunner
from backend.ontologies.explorer import Explorer
from backend.ontologies.store import OntologyStore
from backend.web import api_bp, pages_bp, register_error_handlers


def create_app(test_config: dict | None = None) -> Flask:
    """Build the app; test_config overrides the defaults and the instance config file."""
    # Where uploads, results and the session key live; MIXING_INSTANCE_PATH sets it for deployments.
    instance_path = (test_config or {}).get("INSTANCE_PATH") or os.environ.get("MIXING_INSTANCE_PATH")
    app = Flask(__name__, instance_relative_config=True,
                instance_path=str(Path(instance_path).resolve()) if instance_path else None)
    app.config.from_mapping(
        ONTOLOGY=str(DEFAULT_ONTOLOGY),
        MAX_UPLOAD_BYTES=100 * 1024 * 1024,
        SESSION_COOKIE_SAMESITE="Lax",
        JSON_SORT_KEYS=False,
        SPARQL_TIMEOUT_S=10.0,
        SPARQL_MAX_ROWS=10_000,
        SPARQL_MEMORY_MB=2048,
    )
    if test_config is None:
        app.config.from_pyfile("config.py", silent=True)
        app.config.from_prefixed_env("MIXING")
    else:
        app.config.from_mapping(test_config)
    os.makedirs(app.instance_path, exist_ok=True)
    if app.config.get("MAX_CONTENT_LENGTH") is None:
        # the multipart envelope around the file needs a little room beyond the file itself
        app.config["MAX_CONTENT_LENGTH"] = app.config["MAX_UPLOAD_BYTES"] + 64 * 1024
    if not app.config.get("SECRET_KEY"):
        app.config["SECRET_KEY"] = _secret_key(Path(app.instance_path) / "secret_key")
    app.json.sort_keys = False
    app.json.ensure_ascii = False

    app.extensions["mixing_engine"] = backend.engine(Path(app.config["ONTOLOGY"]))
    app.extensions["sparql_runner"] = SparqlRunner(memory_limit_mb=app.config["SPARQL_MEMORY_MB"])
    app.extensions["ontology_store"] = OntologyStore(
        Path(app.instance_path) / "ontologies", bundled=Path(app.config["ONTOLOGY"])
    )
    app.extensions["ontology_explorer"] = Explorer(app.extensions["ontology_store"])
    register_error_handlers(app)
    app.register_blueprint(pages_bp)
    app.register_blueprint(api_bp)
    app.cli.add_command(infer_command)
    return app


def _secret_key(path: Path) -> str:
    """The instance's session key, made at first start and kept in a file only its owner reads."""
    if not path.exists():
        tmp = path.with_name(f".{path.name}-{secrets.token_hex(4)}")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32))
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)  # fails if another process made the key first; then its key is used
        except FileExistsError:
            pass
        finally:
            tmp.unlink()
    return path.read_text().strip()


def _format(result: dict) -> str:
    """A person-readable rendering of an inference result."""
    lines = []
    task = result["task"]
    lines.append(f"Task         {task['label']}  (from {task['input']!r}, score {task['score']:.0f})")
    for i, ing in enumerate(result["ingredients"]):
        head = "Ingredients  " if i == 0 else "             "
        lines.append(f"{head}{ing['label']}: {ing['type']}  (from {ing['input']!r}, score {ing['score']:.0f})")
    for key in ("tool", "container"):
        obj = result[key]
        if obj:
            dims = " × ".join(f"{d:g}" for d in obj["dimensions"]) if obj["dimensions"] else "?"
            lines.append(f"{key.capitalize():<13}{obj['label'] or '(given size)'}  {dims} m ({obj['dimensions_source']})")
    lines.append(f"Signature    {' + '.join(result['signature'])}")
    lines.append(f"Rule         {result['rule']['name']}: {result['rule']['text']}")
    lines.append("Motions")
    for i, m in enumerate(result["motions"], 1):
        params = ", ".join(f"{k}={v:g}" for k, v in m["parameters"].items())
        radius = m["action_radius"]
        where = f"radius {radius['upper']:g}..{radius['lower']:g} m" if radius else "radius not computed"
        fit = {True: "fits", False: "DOES NOT FIT", None: ""}[m["feasible"]]
        lines.append(f"  {i}. {m['name']}  {where}  {fit}".rstrip())
        lines.append(f"     {params}")
    lines.append("Task tree")
    for step in result["task_tree"]:
        params = ", ".join(f"{k}={v}" for k, v in step["parameters"].items() if v is not None)
        lines.append(f"  {step['step']}. {step['action']}" + (f"  ({params})" if params else ""))
    for w in result["warnings"]:
        lines.append(f"Warning      {w}")
    return "\n".join(lines)


@click.command("infer")
@with_appcontext
@click.option("--task", required=True, help="The task or its verb: stir, mix, beat, whisk, fold.")
@click.option("--ingredient", "ingredients", multiple=True, required=True, help="An ingredient; repeat for more.")
@click.option("--tool", default=None, help="The tool, e.g. whisk.")
@click.option("--container", default=None, help="The container, e.g. pot.")
@click.option("--tool-dimensions", nargs=3, type=float, default=None, help="x y z of the tool in metres.")
@click.option("--container-dimensions", nargs=3, type=float, default=None, help="x y z of the container in metres.")
@click.option("--reasoner", type=click.Choice(["fast", "hermit"]), default="fast", show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print the API's JSON instead of text.")
def infer_command(task, ingredients, tool, container, tool_dimensions, container_dimensions, reasoner, as_json):
    """Infer how to mix: motions, parameters, action radii and the task tree."""
    from flask import current_app

    engine = current_app.extensions["mixing_engine"]
    try:
        request = InferenceRequest.of(
            task=task, ingredients=list(ingredients), tool=tool, container=container,
            tool_dimensions=list(tool_dimensions) if tool_dimensions else None,
            container_dimensions=list(container_dimensions) if container_dimensions else None,
            reasoner=reasoner,
        )
        result = engine.infer(request)
    except MixingError as exc:
        if as_json:
            click.echo(json.dumps(exc.to_dict(), indent=2, ensure_ascii=False))
        else:
            hint = ""
            suggestions = exc.fields.get("suggestions")
            if suggestions:
                hint = "\nClosest: " + ", ".join(f"{s['label']} ({s['score']:.0f})" for s in suggestions)
            click.echo(f"Error ({exc.code}): {exc.message}{hint}", err=True)
        raise SystemExit(2)
    click.echo(json.dumps(result, indent=2, ensure_ascii=False) if as_json else _format(result))
