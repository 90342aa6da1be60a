"""The /api blueprint: thin views over the backend."""

from __future__ import annotations

import json
import math

from flask import Blueprint, current_app, jsonify, request, send_file, session, url_for
from werkzeug.exceptions import RequestEntityTooLarge

from mixing_kb.sim.settings import Settings, check as check_simulation

from ..core.errors import InvalidJSONError, OntologyNotFoundError, RequestError, UploadTooLargeError
from ..core.knowledge import InferenceRequest
from ..core.ontologies.graph import VIEWS as GRAPH_VIEWS
from .openapi import openapi_document

bp = Blueprint("api", __name__, url_prefix="/api")


def _engine():
    return current_app.extensions["mixing_engine"]


def _size(limit: int) -> str:
    return f"{limit / 2**20:.3g} MB" if limit >= 2**20 else f"{limit / 1024:.3g} KB" if limit >= 1024 else f"{limit} bytes"


def _body_too_large(limit: int) -> UploadTooLargeError:
    return UploadTooLargeError(f"The request body is larger than the limit of {_size(limit)} for JSON requests.",
                               limit_bytes=limit)


def _json_body():
    # every JSON request here is small; 100 MB of JSON would become gigabytes of Python objects
    limit = current_app.config["MAX_JSON_BYTES"]
    if (request.content_length or 0) > limit:
        raise _body_too_large(limit)
    raw = request.stream.read(limit + 1)
    if len(raw) > limit:
        raise _body_too_large(limit)
    if not raw.strip():
        raise RequestError("The request body is empty; send a JSON object.")
    try:
        return json.loads(raw)
    except UnicodeDecodeError as exc:
        raise InvalidJSONError("The request body is not UTF-8 text.") from exc
    except json.JSONDecodeError as exc:
        raise InvalidJSONError(
            f"The request body is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}."
        ) from exc
    except RecursionError as exc:
        raise InvalidJSONError("The request body nests too deeply to be read.") from exc


@bp.post("/infer")
def infer():
    return jsonify(_engine().infer(InferenceRequest.from_json(_json_body())))


@bp.get("/vocabulary")
def vocabulary():
    return jsonify(_engine().kb.vocabulary())


@bp.get("/openapi.json")
def openapi():
    return jsonify(openapi_document())


# ---- sparql

_SPARQL_FIELDS = ("query", "timeout_s")


def _sparql_request(body) -> tuple[str, float]:
    """The query and its time limit from a decoded body; RequestError names the first thing wrong."""
    if not isinstance(body, dict):
        raise RequestError('The request body must be a JSON object such as {"query": "ASK { ?s ?p ?o }"}.')
    unknown = sorted(set(body) - set(_SPARQL_FIELDS))
    if unknown:
        raise RequestError(f"Unknown field {unknown[0]!r}; the fields are {', '.join(_SPARQL_FIELDS)}.", field=unknown[0])
    query = body.get("query")
    if not isinstance(query, str) or not query.strip():
        raise RequestError("The field 'query' must be a non-empty string with a SPARQL query.", field="query")
    maximum = current_app.config["SPARQL_TIMEOUT_S"]
    timeout_s = body.get("timeout_s", maximum)
    number = isinstance(timeout_s, (int, float)) and not isinstance(timeout_s, bool) and math.isfinite(timeout_s)
    if not number or not 0 < timeout_s <= maximum:
        raise RequestError(
            f"The field 'timeout_s' must be a number of seconds above 0 and at most {maximum:g}.",
            field="timeout_s", maximum=maximum,
        )
    return query, float(timeout_s)


@bp.post("/ontologies/<ontology_id>/sparql")
def sparql(ontology_id: str):
    query, timeout_s = _sparql_request(_json_body())
    store = current_app.extensions.get("ontology_store")
    if store is None:
        raise OntologyNotFoundError(f"No ontology has the id {ontology_id!r}: this server keeps no ontologies.")
    path = store.ntriples_path(ontology_id)
    runner = current_app.extensions["sparql_runner"]
    return jsonify(runner.run(path, query, timeout_s=timeout_s, max_rows=current_app.config["SPARQL_MAX_ROWS"]))


# ---- ontologies

_OWN = "ontologies"  # the session's list of the ids this client uploaded
_OWN_MAX = 50


def _store():
    return current_app.extensions["ontology_store"]


def _own_ids() -> list[str]:
    ids = session.get(_OWN)
    return [i for i in ids if isinstance(i, str)] if isinstance(ids, list) else []


def _too_large(*, parsing: bool = False) -> UploadTooLargeError:
    limit = current_app.config["MAX_UPLOAD_BYTES"]
    length, most = request.content_length, request.max_content_length
    if parsing and length is not None and (most is None or length <= most):
        # within the size limit, so werkzeug's form limits stopped it: a big text field or very many parts
        return UploadTooLargeError(
            f"The form holds more than the file: a field other than 'file' over {_size(request.max_form_memory_size)} "
            f"or more than {request.max_form_parts} parts; send the file alone, as the field 'file'.",
            limit_bytes=request.max_form_memory_size,
        )
    return UploadTooLargeError(f"The upload is larger than the limit of {_size(limit)}.", limit_bytes=limit)


@bp.post("/ontologies")
def upload_ontology():
    try:
        upload = request.files.get("file")
    except RequestEntityTooLarge:
        raise _too_large(parsing=True) from None
    if upload is None:
        raise RequestError("Send the ontology file as the multipart form field 'file'.", field="file")
    limit = current_app.config["MAX_UPLOAD_BYTES"]
    data = upload.read(limit + 1)
    if len(data) > limit:
        raise _too_large()
    record = _store().add(data, filename=upload.filename)
    session[_OWN] = [*_own_ids(), record.id][-_OWN_MAX:]
    response = jsonify(record.to_dict())
    response.status_code = 201
    response.headers["Location"] = url_for("api.get_ontology", ontology_id=record.id)
    return response


@bp.get("/ontologies")
def list_ontologies():
    own = _own_ids()
    records = _store().list(own)
    still = [r.id for r in records if r.id in own]
    if set(still) != set(own):
        session[_OWN] = still
    return jsonify({"ontologies": [r.to_dict() for r in records]})


@bp.get("/ontologies/<ontology_id>")
def get_ontology(ontology_id: str):
    return jsonify(_store().get(ontology_id).to_dict())


@bp.delete("/ontologies/<ontology_id>")
def delete_ontology(ontology_id: str):
    _store().delete(ontology_id)
    current_app.extensions["ontology_explorer"].forget(ontology_id)
    if ontology_id in _own_ids():
        session[_OWN] = [i for i in _own_ids() if i != ontology_id]
    return "", 204


# ---- graph, search and query builder


def _explored(ontology_id: str):
    return current_app.extensions["ontology_explorer"].get(ontology_id)


def _int_arg(name: str, default: int, maximum: int) -> int:
    raw = request.args.get(name)
    if raw is None:
        return default
    try:
        value = int(raw)
    except ValueError:
        raise RequestError(f"'{name}' must be a whole number.", field=name) from None
    if not 1 <= value <= maximum:
        raise RequestError(f"'{name}' must be between 1 and {maximum}.", field=name)
    return value


@bp.get("/ontologies/<ontology_id>/graph")
def ontology_graph(ontology_id: str):
    raw = request.args.get("views", "")
    views = raw.split(",") if raw else []  # "views=" is the default view; "classes,,properties" is a typo
    unknown = [v for v in views if v not in GRAPH_VIEWS]
    if unknown:
        raise RequestError(f"Unknown view {unknown[0]!r}; the views are {', '.join(GRAPH_VIEWS)}.", field="views")
    body = _explored(ontology_id).graph_json(tuple({"classes", *views}))
    return current_app.response_class(body, mimetype="application/json")


def _q_arg() -> str:
    query = request.args.get("q", "")
    if len(query) > 200:
        raise RequestError("'q' is longer than 200 characters.", field="q")
    return query


@bp.get("/ontologies/<ontology_id>/search")
def ontology_search(ontology_id: str):
    query = _q_arg()
    hits = _explored(ontology_id).index.search(query, limit=_int_arg("limit", 20, 100))
    return jsonify({"query": query, "hits": hits})


@bp.get("/ontologies/<ontology_id>/query/subjects")
def query_subjects(ontology_id: str):
    subjects = _explored(ontology_id).builder.subjects(q=_q_arg(), limit=_int_arg("limit", 500, 5000))
    return jsonify({"subjects": subjects})


def _required_arg(name: str) -> str:
    value = request.args.get(name)
    if not value:
        raise RequestError(f"The query parameter '{name}' is missing.", field=name)
    return value


@bp.get("/ontologies/<ontology_id>/query/predicates")
def query_predicates(ontology_id: str):
    subject = _required_arg("subject")
    return jsonify({"subject": subject, "predicates": _explored(ontology_id).builder.predicates(subject)})


@bp.get("/ontologies/<ontology_id>/query/objects")
def query_objects(ontology_id: str):
    subject, predicate = _required_arg("subject"), _required_arg("predicate")
    objects = _explored(ontology_id).builder.objects(subject, predicate)
    return jsonify({"subject": subject, "predicate": predicate, "objects": objects})


@bp.post("/ontologies/<ontology_id>/query")
def query_views(ontology_id: str):
    body = _json_body()
    if not isinstance(body, dict) or "triples" not in body:
        raise RequestError('Send {"triples": [{"subject": ..., "predicate": ..., "object": ...}, ...]}.', field="triples")
    return jsonify({"views": _explored(ontology_id).builder.views(body["triples"])})


# ---- simulations

_FILE_TYPES = {"snapshot.png": "image/png", "trajectory.svg": "image/svg+xml", "planned.csv": "text/csv",
               "executed.csv": "text/csv"}
_LINKS = (("snapshot_url", "snapshot.png"), ("plot_url", "trajectory.svg"), ("planned_csv_url", "planned.csv"),
          ("executed_csv_url", "executed.csv"))


def _jobs():
    return current_app.extensions["simulation_jobs"]


@bp.post("/simulations")
def create_simulation():
    body = _json_body()
    if not isinstance(body, dict):
        raise RequestError("The request body must be a JSON object: an inference request with optional \"settings\".")
    settings = Settings.from_json(body.get("settings"))
    inference = _engine().infer(InferenceRequest.from_json({k: v for k, v in body.items() if k != "settings"}))
    check_simulation(inference, force=settings.force)
    job_id = _jobs().submit(inference, settings.to_json())
    status_url = url_for("api.get_simulation", simulation_id=job_id)
    response = jsonify({"id": job_id, "status_url": status_url})
    response.status_code = 202
    response.headers["Location"] = status_url
    return response


@bp.get("/simulations/<simulation_id>")
def get_simulation(simulation_id: str):
    job = _jobs().get(simulation_id)
    if job["result"] is not None:
        for field, name in _LINKS:
            job["result"][field] = url_for("api.simulation_file", simulation_id=simulation_id, name=name)
    return jsonify(job)


@bp.get("/simulations/<simulation_id>/<name>")
def simulation_file(simulation_id: str, name: str):
    path = _jobs().file(simulation_id, name)
    response = send_file(path, mimetype=_FILE_TYPES[name], max_age=3600)
    response.headers["X-Content-Type-Options"] = "nosniff"
    return response
