"""The Flask application: create_app(test_config=None), blueprints, error handlers, CLI commands."""

from __future__ import annotations

import json
import os
import secrets
import sys
from contextlib import contextmanager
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
from sim.jobs import SimulationJobs, write_run


def create_app(test_config: dict | None = None) -> Flask:
    """Build the app; test_config overrides the defaults and the instance config file."""
    # Where uploads, results and the session key live; MIXING_INSTANCE_PATH sets it for deployments.
    instance_path = (test_config or {}).get("INSTANCE_PATH") or os.environ.get("MIXING_INSTANCE_PATH")
    app = Flask(__name__, instance_relative_config=True,
                instance_path=str(Path(instance_path).resolve()) if instance_path else None)
    app.config.from_mapping(
        ONTOLOGY=str(DEFAULT_ONTOLOGY),
        MAX_UPLOAD_BYTES=100 * 1024 * 1024,
        MAX_JSON_BYTES=1024 * 1024,
        SESSION_COOKIE_SAMESITE="Lax",
        JSON_SORT_KEYS=False,
        SPARQL_TIMEOUT_S=10.0,
        SPARQL_MAX_ROWS=10_000,
        SPARQL_MEMORY_MB=2048,
        SIM_WORKERS=1,
        SIM_MAX_QUEUED=8,
        SIM_TIMEOUT_S=120.0,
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
    app.extensions["simulation_jobs"] = SimulationJobs(
        Path(app.instance_path) / "simulations", workers=app.config["SIM_WORKERS"],
        max_queued=app.config["SIM_MAX_QUEUED"], timeout_s=app.config["SIM_TIMEOUT_S"],
    )
    register_error_handlers(app)
    app.register_blueprint(pages_bp)
    app.register_blueprint(api_bp)
    app.cli.add_command(infer_command)
    app.cli.add_command(simulate_command)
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


def _plan_options(*, objects_required: bool):
    """The options naming a task, its ingredients, the tool and the container, shared by infer and simulate."""
    options = [
        click.option("--task", required=True, help="The task or its verb: stir, mix, beat, whisk, fold."),
        click.option("--ingredient", "ingredients", multiple=True, required=True, help="An ingredient; repeat for more."),
        click.option("--tool", required=objects_required, default=None, help="The tool, e.g. whisk."),
        click.option("--container", required=objects_required, default=None, help="The container, e.g. pot."),
        click.option("--tool-dimensions", nargs=3, type=float, default=None, help="x y z of the tool in metres."),
        click.option("--container-dimensions", nargs=3, type=float, default=None, help="x y z of the container in metres."),
    ]

    def apply(command):
        for option in reversed(options):
            command = option(command)
        return command

    return apply


def _request(task, ingredients, tool, container, tool_dimensions, container_dimensions, **extra) -> InferenceRequest:
    return InferenceRequest.of(
        task=task, ingredients=list(ingredients), tool=tool, container=container,
        tool_dimensions=list(tool_dimensions) if tool_dimensions else None,
        container_dimensions=list(container_dimensions) if container_dimensions else None, **extra,
    )


@click.command("infer")
@with_appcontext
@_plan_options(objects_required=False)
@click.option("--reasoner", type=click.Choice(["fast", "hermit"]), default="fast", show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print the API's JSON instead of text.")
def infer_command(task, ingredients, tool, container, tool_dimensions, container_dimensions, reasoner, as_json):
    """Infer how to mix: motions, parameters, action radii and the task tree."""
    from flask import current_app

    engine = current_app.extensions["mixing_engine"]
    try:
        result = engine.infer(_request(task, ingredients, tool, container, tool_dimensions, container_dimensions,
                                       reasoner=reasoner))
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


@contextmanager
def _stdout_to_stderr():
    """Send what pybullet's C code prints to the terminal's stderr, so stdout holds only the answer."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


@click.command("simulate")
@with_appcontext
@_plan_options(objects_required=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="simulation", show_default=True,
              help="Folder for result.json, snapshot.png, trajectory.svg and the CSVs.")
@click.option("--force", is_flag=True, help="Run a motion the tool does not fit, to see the contacts.")
@click.option("--density", type=float, default=None, help="Waypoints per metre of path.")
@click.option("--repetitions", type=int, default=None, help="Repetitions of each motion.")
@click.option("--json", "as_json", is_flag=True, help="Print the result JSON instead of a summary.")
def simulate_command(task, ingredients, tool, container, tool_dimensions, container_dimensions, out_dir, force,
                     density, repetitions, as_json):
    """Run the inferred task tree in a headless pybullet simulation here, with a progress bar."""
    from flask import current_app

    from sim.settings import Settings

    engine = current_app.extensions["mixing_engine"]
    try:
        settings = Settings.from_json({"force": force, "density": density, "repetitions": repetitions})
        inference = engine.infer(_request(task, ingredients, tool, container, tool_dimensions, container_dimensions))
        with _stdout_to_stderr():
            from sim.plan import simulate

            with click.progressbar(length=1000, label="Simulating", file=sys.stderr, show_eta=False,
                                   item_show_func=lambda phase: phase) as bar:
                def progress(fraction: float, phase: str) -> None:
                    bar.update(max(0, int(fraction * 1000) - bar.pos), phase)

                run = simulate(inference, settings, progress=progress)
    except MixingError as exc:
        if as_json:
            click.echo(json.dumps(exc.to_dict(), indent=2, ensure_ascii=False))
        else:
            click.echo(f"Error ({exc.code}): {exc.message}", err=True)
        raise SystemExit(1 if exc.status >= 500 else 2)
    out = Path(out_dir)
    write_run(out, run.files())
    result = run.result
    if as_json:
        click.echo(json.dumps(result, indent=2, ensure_ascii=False))
        return
    m = result["metrics"]
    click.echo(f"Motions      {' then '.join(result['motions'])}" + ("  (forced)" if result["forced"] else ""))
    click.echo(f"Robot        {result['setup']['robot']}")
    click.echo("Container    held by a fixture (a fixed constraint), in place of a second arm")
    for phase in result["phases"]:
        click.echo(f"  {'ok ' if phase['ok'] else 'FAIL'} {phase['name']:<34} {phase['wall_time_s']:6.2f} s wall "
                   f"{phase['sim_time_s']:6.2f} s sim  {phase['contacts']} contacts")
    click.echo(f"Tracking     {m['tracking_error_mm']['mean']:.2f} mm mean, {m['tracking_error_mm']['max']:.2f} mm max "
               f"over {m['waypoints']} waypoints")
    click.echo(f"Contacts     {m['tool_container_contacts']} steps with tool-container contact")
    click.echo(f"Max radius   {m['max_radius_m'] * 1000:.1f} mm from the container's axis")
    click.echo(f"Time         {m['wall_time_s']:.2f} s wall, {m['sim_time_s']:.2f} s simulated ({m['realtime_factor']:.1f}x)")
    for name in ("snapshot.png", "trajectory.svg", "result.json"):
        click.echo(f"Wrote        {out / name}")
