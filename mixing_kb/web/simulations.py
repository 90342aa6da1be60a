"""The simulations blueprint: queue a run of the inferred plan, poll it, fetch its pictures and waypoints."""

from __future__ import annotations

from flask import Blueprint, current_app, jsonify, send_file, url_for

from ..core.models import SimulationRequest
from ..sim.settings import Settings, check
from .inference import engine
from .inputs import body

bp = Blueprint("simulations", __name__, url_prefix="/api/simulations")

_FILE_TYPES = {"snapshot.png": "image/png", "trajectory.svg": "image/svg+xml", "planned.csv": "text/csv",
               "executed.csv": "text/csv"}
_LINKS = (("snapshot_url", "snapshot.png"), ("plot_url", "trajectory.svg"), ("planned_csv_url", "planned.csv"),
          ("executed_csv_url", "executed.csv"))


def _jobs():
    return current_app.extensions["simulation_jobs"]


@bp.post("")
def create_simulation():
    asked = body(SimulationRequest)
    settings = Settings.of(asked.settings)
    inference = engine().infer(asked, admission=current_app.extensions["admission"]["hermit"])
    check(inference, force=settings.force)
    job_id = _jobs().submit(inference, settings.to_json())
    status_url = url_for("simulations.get_simulation", simulation_id=job_id)
    response = jsonify({"id": job_id, "status_url": status_url})
    response.status_code = 202
    response.headers["Location"] = status_url
    return response


@bp.get("/<simulation_id>")
def get_simulation(simulation_id: str):
    job = _jobs().get(simulation_id)
    if job["result"] is not None:
        for field, name in _LINKS:
            job["result"][field] = url_for("simulations.simulation_file", simulation_id=simulation_id, name=name)
    return jsonify(job)


@bp.get("/<simulation_id>/<name>")
def simulation_file(simulation_id: str, name: str):
    path = _jobs().file(simulation_id, name)
    response = send_file(path, mimetype=_FILE_TYPES[name], max_age=3600)
    response.headers["X-Content-Type-Options"] = "nosniff"
    return response
