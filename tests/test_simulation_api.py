"""Simulation jobs in real spawned workers, and the /api/simulations endpoints and CLI over them."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.sim.jobs import SimulationJobs
from probes import HANG_S, wait_until

STIR = {"task": "stir", "ingredients": ["milk"], "tool": "wooden spoon", "container": "salad bowl"}


def make_app(instance: Path, **config):
    return create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(instance), **config})


@pytest.fixture(scope="module")
def flow(tmp_path_factory):
    """One simulation over HTTP, start to finish, with what was seen on the way."""
    instance = tmp_path_factory.mktemp("sim") / "instance"
    app = make_app(instance)
    client = app.test_client()
    posted = client.post("/api/simulations", json={**STIR, "settings": {"repetitions": 1}})
    body = posted.get_json()
    early = client.get(f"{body['status_url']}/snapshot.png")
    seen = []

    def finished() -> bool:
        seen.append(client.get(body["status_url"]).get_json())
        return seen[-1]["status"] in ("done", "failed")

    wait_until(finished, "the simulation finishing", every_s=0.05)
    yield {"instance": instance, "app": app, "client": client, "posted": posted, "early": early, "seen": seen,
           "final": seen[-1]}
    app.extensions["simulation_jobs"].close()


def test_post_answers_202_with_the_status_url(flow):
    posted = flow["posted"]
    body = posted.get_json()
    assert posted.status_code == 202
    assert body["status_url"] == f"/api/simulations/{body['id']}"
    assert posted.headers["Location"] == body["status_url"]


def test_the_job_runs_to_done_with_progress_rising_to_1(flow, validate):
    seen = flow["seen"]
    for status in seen:
        validate(status, "Simulation")
    assert flow["final"]["status"] == "done", flow["final"]["error"]
    progress = [s["progress"] for s in seen]
    assert progress == sorted(progress) and progress[-1] == 1.0
    assert any(0 < p < 1 for p in progress)
    assert {s["status"] for s in seen} >= {"running", "done"}


def test_the_done_result_links_its_pictures(flow):
    result = flow["final"]["result"]
    job_id = flow["final"]["id"]
    assert result["snapshot_url"] == f"/api/simulations/{job_id}/snapshot.png"
    assert result["plot_url"] == f"/api/simulations/{job_id}/trajectory.svg"
    assert result["metrics"]["tool_container_contacts"] == 0
    assert result["metrics"]["tracking_error_mm"]["max"] < 5.0


def test_the_pictures_are_404_json_until_done(flow):
    early = flow["early"]
    assert early.status_code == 404
    assert early.get_json()["error"]["code"] == "simulation_not_ready"


def test_the_snapshot_is_a_png_and_the_plot_parses(flow):
    client, result = flow["client"], flow["final"]["result"]
    png = client.get(result["snapshot_url"])
    assert png.status_code == 200 and png.mimetype == "image/png"
    assert png.data[:8] == b"\x89PNG\r\n\x1a\n"
    svg = client.get(result["plot_url"])
    assert svg.mimetype == "image/svg+xml"
    assert ET.fromstring(svg.data).tag.endswith("svg")


def test_the_csvs_hold_one_row_per_waypoint(flow):
    client, result = flow["client"], flow["final"]["result"]
    waypoints = result["metrics"]["waypoints"]
    for url in (result["planned_csv_url"], result["executed_csv_url"]):
        lines = client.get(url).get_data(as_text=True).strip().splitlines()
        assert len(lines) == waypoints + 1


def test_results_survive_a_new_app_on_the_same_instance_path(flow):
    again = make_app(flow["instance"]).test_client()
    body = again.get(flow["posted"].get_json()["status_url"]).get_json()
    assert body["status"] == "done"
    assert body["result"]["metrics"] == flow["final"]["result"]["metrics"]
    assert again.get(body["result"]["snapshot_url"]).data[:4] == b"\x89PNG"


def test_an_unknown_simulation_is_404_json(flow, validate):
    for url in ("/api/simulations/AAAAAAAAAAAAAAAAAAAAAA", "/api/simulations/../../secret_key",
                f"/api/simulations/{flow['final']['id']}/job.json"):
        response = flow["client"].get(url)
        assert response.status_code == 404
        validate(response.get_json(), "Error")


@pytest.mark.parametrize("body, status, code", [
    ("not json", 400, "invalid_json"),
    ([STIR], 400, "invalid_request"),
    ({"ingredients": ["milk"]}, 400, "invalid_request"),
    ({**STIR, "speed": 3}, 400, "invalid_request"),
    ({**STIR, "settings": {"force": "yes"}}, 400, "invalid_request"),
    ({**STIR, "settings": {"density": -1}}, 400, "invalid_request"),
    ({**STIR, "settings": {"repetitions": 1000}}, 400, "invalid_request"),
    ({**STIR, "settings": {"gravity": 0}}, 400, "invalid_request"),
    ({**STIR, "tool": "chainsaw"}, 422, "unknown_name"),
    ({"task": "stir", "ingredients": ["milk"], "container": "pot"}, 422, "missing_dimensions"),
    ({"task": "stir", "ingredients": ["milk"], "tool": "whisk"}, 422, "missing_dimensions"),
    ({**STIR, "tool": "whisk", "container": "pasta bowl"}, 422, "infeasible_motion"),
    ({**STIR, "ingredients": ["bacon"]}, 422, "no_rule"),
])
def test_bad_requests_are_4xx_and_start_nothing(app, client, validate, body, status, code):
    if isinstance(body, str):
        response = client.post("/api/simulations", data=body, content_type="application/json")
    else:
        response = client.post("/api/simulations", json=body)
    assert response.status_code == status
    validate(response.get_json(), "Error")
    assert response.get_json()["error"]["code"] == code
    assert not any((Path(app.instance_path) / "simulations").iterdir())


def test_an_infeasible_motion_says_why_with_the_numbers(client):
    body = {**STIR, "tool": "whisk", "container": "pasta bowl"}
    error = client.post("/api/simulations", json=body).get_json()["error"]
    assert error["motion"] == "CircularMotion"
    assert error["action_radius"] == {"upper": -0.006, "lower": 0.0}
    assert "0.14" in error["message"] and "0.11" in error["message"]


def test_a_full_queue_answers_429_with_the_limit(tmp_path, validate):
    app = make_app(tmp_path / "instance", SIM_MAX_QUEUED=1, SIM_WORKERS=1)
    client = app.test_client()
    try:
        answers = [client.post("/api/simulations", json=STIR) for _ in range(4)]
    finally:
        app.extensions["simulation_jobs"].close()
    statuses = [a.status_code for a in answers]
    assert 429 in statuses and statuses.index(429) <= 2  # one running, one waiting, then full
    refused = answers[statuses.index(429)].get_json()
    validate(refused, "Error")
    assert refused["error"]["code"] == "queue_full" and refused["error"]["limit"] == 1


def test_a_killed_worker_fails_its_job_and_the_next_job_still_runs(tmp_path):
    jobs = SimulationJobs(tmp_path / "simulations", workers=1, max_queued=4, timeout_s=HANG_S)
    from mixing_kb import infer

    inference = infer(**STIR)
    try:
        victim = jobs.submit(inference, {"repetitions": 3})
        after = jobs.submit(inference, {"repetitions": 1})
        # well inside the run, past the worker's start
        wait_until(lambda: jobs.get(victim)["progress"] > 0.1, "the first job running past 10 %", every_s=0.02)
        os.kill(jobs.worker_pid(victim), signal.SIGKILL)
        wait_until(lambda: jobs.get(after)["status"] in ("done", "failed"), "the next job finishing", every_s=0.05)
    finally:
        jobs.close()
    killed = jobs.get(victim)
    assert killed["status"] == "failed"
    assert killed["error"]["code"] == "worker_died" and killed["error"]["exit_code"] == -signal.SIGKILL
    assert "signal 9" in killed["error"]["message"]
    assert jobs.get(after)["status"] == "done"


def test_a_worker_past_its_time_limit_is_stopped_and_failed(tmp_path):
    jobs = SimulationJobs(tmp_path / "simulations", workers=1, max_queued=2, timeout_s=0.3)
    from mixing_kb import infer

    try:
        job = jobs.submit(infer(**STIR), {})
        wait_until(lambda: jobs.get(job)["status"] in ("done", "failed"), "the job ending", every_s=0.05)
    finally:
        jobs.close()
    error = jobs.get(job)["error"]
    assert error["code"] == "simulation_timeout" and error["limit_s"] == 0.3


def _exit() -> None:
    pass


def test_a_job_left_running_by_a_stopped_server_is_failed_on_restart(tmp_path):
    gone = multiprocessing.get_context("spawn").Process(target=_exit)
    gone.start()
    gone.join()
    folder = tmp_path / "simulations" / ("x" * 22)
    folder.mkdir(parents=True)
    (folder / "job.json").write_text(json.dumps({"inference": {}, "settings": {}}))
    (folder / "status.json").write_text(json.dumps({"status": "running", "progress": 0.4, "owner": gone.pid}))
    job = SimulationJobs(tmp_path / "simulations").get("x" * 22)
    assert job["status"] == "failed" and job["error"]["code"] == "worker_died"


def test_openapi_documents_the_simulation_endpoints(openapi):
    paths = openapi["paths"]
    assert {"/api/simulations", "/api/simulations/{id}", "/api/simulations/{id}/{file}"} <= set(paths)
    assert set(paths["/api/simulations"]["post"]["responses"]) >= {"202", "400", "422", "429"}
    assert "settings" in openapi["components"]["schemas"]["SimulationRequest"]["properties"]


def test_the_cli_runs_one_and_writes_the_pictures(app, tmp_path):
    out = tmp_path / "out"
    result = app.test_cli_runner().invoke(args=[
        "simulate", "--task", "stir", "--ingredient", "milk", "--tool", "wooden spoon", "--container", "pot",
        "--repetitions", "1", "--out", str(out), "--json",
    ])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["motions"] == ["CircularMotion"] and body["metrics"]["tool_container_contacts"] == 0
    assert (out / "snapshot.png").read_bytes()[:4] == b"\x89PNG"
    assert ET.parse(out / "trajectory.svg").getroot().tag.endswith("svg")
    assert json.loads((out / "result.json").read_text()) == body


def test_the_cli_refuses_an_infeasible_motion_with_status_2(app, tmp_path):
    result = app.test_cli_runner().invoke(args=[
        "simulate", "--task", "stir", "--ingredient", "milk", "--tool", "whisk", "--container", "pasta bowl",
        "--out", str(tmp_path / "out"),
    ])
    assert result.exit_code == 2
    assert "infeasible_motion" in result.stderr and not (tmp_path / "out").exists()
