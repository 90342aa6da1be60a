"""The OpenAPI document against the app: schemathesis sends generated requests to every operation, in process."""

from __future__ import annotations

import collections
import io
import json
import os

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.generation.value import GeneratedValue
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    negative_data_rejection,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
    unsupported_method,
)

from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.web.openapi import openapi_document

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance,
          response_headers_conformance, negative_data_rejection, unsupported_method]
# Enough for thousands of requests over all operations in well under a minute; raise it for a deeper run.
EXAMPLES = int(os.environ.get("MIXING_FUZZ_EXAMPLES", "200"))
SMALL = {
    "small.ttl": b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n@prefix : <http://x.org/o#> .\n"
                 b"<http://x.org/o> a owl:Ontology . :A a owl:Class . "
                 b":B a owl:Class ; <http://www.w3.org/2000/01/rdf-schema#subClassOf> :A .\n",
    "small.obo": b"format-version: 1.2\nontology: food\n\n[Term]\nid: FOOD:1\nname: food\n\n"
                 b"[Term]\nid: FOOD:2\nname: milk\nis_a: FOOD:1\n",
    "small.ofn": b"Prefix(:=<http://x.org/o#>)\nOntology(<http://x.org/o>\nDeclaration(Class(:A))\n"
                 b"SubClassOf(:A ObjectSomeValuesFrom(:p :B))\n)\n",
}

schema = schemathesis.openapi.from_dict(openapi_document())
# What the hooks below mix into the generated requests, so that they reach real ontologies and real names too.
REAL: dict = {}
SEEN: collections.Counter = collections.Counter()


def _upload(client, name: str) -> str:
    response = client.post("/api/ontologies", data={"file": (io.BytesIO(SMALL[name]), name)})
    assert response.status_code == 201
    return response.get_json()["id"]


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory):
    """The app under test with small limits and one simulation queued at most, and real names and ids to aim at."""
    app = create_app({
        "TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY),
        "INSTANCE_PATH": str(tmp_path_factory.mktemp("fuzz") / "instance"),
        "SPARQL_TIMEOUT_S": 2.0, "MAX_UPLOAD_BYTES": 256 * 1024, "SIM_MAX_QUEUED": 1, "SIM_TIMEOUT_S": 30.0,
    })
    client = app.test_client()
    builder = "/api/ontologies/mixing/query"
    for subject in client.get(f"{builder}/subjects").get_json()["subjects"]:
        query = {"subject": subject["id"]}
        predicates = client.get(f"{builder}/predicates", query_string=query).get_json()["predicates"]
        if predicates:
            break
    predicate = predicates[0]["predicate"]
    query = {"subject": subject["id"], "predicate": predicate}
    objects = client.get(f"{builder}/objects", query_string=query).get_json()["objects"]
    REAL.update(
        vocabulary=client.get("/api/vocabulary").get_json(), uploaded=_upload(client, "small.ofn"),
        doomed=[_upload(client, "small.ttl") for _ in range(3)],  # for DELETE to find, once each
        subject=subject["id"], predicate=predicate, object=objects[0]["id"], simulations=[],
    )
    yield app
    if "simulation_jobs" in app.extensions:
        app.extensions["simulation_jobs"].close()
    app.extensions["sparql_runner"].close()


def _operation(context) -> tuple[str, str]:
    return context.operation.method.upper(), context.operation.path


def _valid_request(*, simulation: bool) -> st.SearchStrategy:
    """Requests of real names from the vocabulary; a simulation needs its tool and container."""
    v = REAL["vocabulary"]

    def names(kind):
        return st.sampled_from([t["label"] for t in v[kind]])

    things = {"tool": names("tools"), "container": names("containers")}
    return st.fixed_dictionaries(
        {"task": names("tasks"), "ingredients": st.lists(names("ingredients"), min_size=1, max_size=3),
         **(things if simulation else {})},
        # HermiT takes about 3.5 s a request (tests/test_reasoner.py runs it); generated names reach it rarely
        optional={"reasoner": st.just("fast"), **({} if simulation else things)},
    )


def _mixed(strategy, *alternatives):
    """The generated values, and in positive cases (plain values, not negative GeneratedValue) the alternatives too."""
    def pick(value):
        if isinstance(value, GeneratedValue) or not isinstance(value, dict):
            return st.just(value)
        return st.sampled_from([value, *(alternative(value) for alternative in alternatives)])

    return strategy.flatmap(pick)


def _aimed(build):
    """A generation hook that mixes REAL values in once the fixture has found them; it also runs at collection."""
    def hook(context, strategy):
        # chosen at each draw, not when the hook runs, so that strategies made at collection aim too
        return st.just(None).flatmap(lambda _: build(context, strategy) if REAL else strategy)

    hook.__name__ = build.__name__
    return schema.hook(hook)


@_aimed
def before_generate_path_parameters(context, strategy):
    method, path = _operation(context)
    if path.startswith("/api/simulations/{id}"):
        return _mixed(strategy, *(lambda p, i=i: {**p, "id": i} for i in REAL["simulations"][:1]))
    if not path.startswith("/api/ontologies/{id}"):
        return strategy
    ids = ["mixing", *(REAL["doomed"] if method == "DELETE" else [REAL["uploaded"]])]
    return _mixed(strategy, *(lambda p, i=i: {**p, "id": i} for i in ids))


@_aimed
def before_generate_query(context, strategy):
    _, path = _operation(context)
    real = {
        "/api/ontologies/{id}/query/predicates": {"subject": REAL["subject"]},
        "/api/ontologies/{id}/query/objects": {"subject": REAL["subject"], "predicate": REAL["predicate"]},
    }.get(path)
    return strategy if real is None else _mixed(strategy, lambda q: {**q, **real})


@_aimed
def before_generate_body(context, strategy):
    method, path = _operation(context)
    if (method, path) in (("POST", "/api/infer"), ("POST", "/api/simulations")):
        valid = _valid_request(simulation=path == "/api/simulations")
        return strategy.flatmap(lambda b: st.just(b) if isinstance(b, GeneratedValue) else st.one_of(st.just(b), valid))
    if (method, path) == ("POST", "/api/ontologies"):
        return _mixed(strategy, *(lambda b, name=name: {"file": SMALL[name]} for name in sorted(SMALL)))
    if (method, path) == ("POST", "/api/ontologies/{id}/query"):
        triple = {"subject": REAL["subject"], "predicate": REAL["predicate"], "object": REAL["object"]}
        return _mixed(strategy, lambda b: {"triples": [triple]})
    if (method, path) == ("POST", "/api/ontologies/{id}/sparql"):
        return _mixed(strategy, *(lambda b, q=q: q for q in (
            {"query": "ASK { ?s ?p ?o }"}, {"query": "SELECT * WHERE { ?s ?p ?o } LIMIT 3", "timeout_s": 1},
            {"query": "CONSTRUCT WHERE { ?s ?p ?o } LIMIT 2"}, {"query": "DESCRIBE <http://x.org/o#A>"},
        )))
    return strategy


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
def test_every_operation_answers_within_its_schema(fuzzed, case):
    response = case.call_and_validate(app=fuzzed, checks=CHECKS)
    label = f"{case.operation.method.upper()} {case.operation.path}"
    SEEN[label, response.status_code] += 1
    if label == "POST /api/simulations" and response.status_code == 202 and not REAL["simulations"]:
        REAL["simulations"].append(json.loads(response.content)["id"])


def test_the_fuzzing_sent_thousands_of_requests_and_reached_every_operation():
    if not SEEN:
        pytest.skip("runs after the fuzzing above, in the same session")
    total = sum(SEEN.values())
    assert total >= 2000, SEEN
    ok = {label for (label, status), n in SEEN.items() if 200 <= status < 300}
    # A simulation's files are there only once a run is done, which takes longer than the fuzzing.
    waiting = {"GET /api/simulations/{id}/{file}"}
    operations = {f"{op.ok().method.upper()} {op.ok().path}" for op in schema.get_all_operations()}
    assert operations - waiting <= ok, sorted(operations - waiting - ok)
