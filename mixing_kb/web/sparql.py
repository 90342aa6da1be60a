"""The SPARQL blueprint: one read-only query on a kept ontology."""

from __future__ import annotations

from flask import Blueprint, current_app, jsonify

from ..core.errors import OntologyNotFoundError
from ..core.models import SparqlRequest
from .inputs import body

bp = Blueprint("sparql", __name__, url_prefix="/api")


@bp.post("/ontologies/<ontology_id>/sparql")
def sparql(ontology_id: str):
    limit = current_app.config["SPARQL_TIMEOUT_S"]
    asked = body(SparqlRequest, timeout_s=limit)
    store = current_app.extensions.get("ontology_store")
    if store is None:
        raise OntologyNotFoundError(f"No ontology has the id {ontology_id!r}: this server keeps no ontologies.")
    path = store.ntriples_path(ontology_id)
    runner = current_app.extensions["sparql_runner"]
    timeout_s = limit if asked.timeout_s is None else asked.timeout_s
    return jsonify(runner.run(path, asked.query, timeout_s=timeout_s, max_rows=current_app.config["SPARQL_MAX_ROWS"]))
