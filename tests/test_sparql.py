"""Read-only SPARQL: the lexical checks, real pyoxigraph workers with their limits, and the endpoint."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import socket
import threading
import time

import pyoxigraph as ox
import pytest

from mixing_kb.core.errors import (
    OntologyNotFoundError,
    QueryAbortedError,
    QueryError,
    QueryRefusedError,
    QueryTimeoutError,
)
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.core.ontologies.sparql import MAX_DEPTH, MAX_QUERY_BYTES, SparqlRunner, check_query
from probes import HANG_S, cpu_seconds, wait_until

MIX = "http://www.ease-crc.org/ont/mixing#"
PREFIXES = (
    f"PREFIX mix: <{MIX}>\n"
    "PREFIX owl: <http://www.w3.org/2002/07/owl#>\n"
    "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n"
)
# Counting a cartesian product over all ~2000 triples: 8e9 rows, no row to stream early.
RUNAWAY = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"
UPDATES = [
    "INSERT DATA { <http://x/a> <http://x/b> <http://x/c> }",
    "DELETE WHERE { ?s ?p ?o }",
    "LOAD <http://example.org/data.ttl>",
    "CLEAR ALL",
    "CREATE GRAPH <http://x/g>",
    "DROP ALL",
    "COPY DEFAULT TO <http://x/g>",
    "MOVE DEFAULT TO <http://x/g>",
    "ADD DEFAULT TO <http://x/g>",
]


@pytest.fixture(scope="session")
def nt_path(tmp_path_factory):
    """The bundled ontology as N-Triples, as the ontology store keeps it."""
    path = tmp_path_factory.mktemp("sparql") / "data.nt"
    graph = ox.parse(path=str(DEFAULT_ONTOLOGY), format=ox.RdfFormat.RDF_XML)
    path.write_bytes(ox.serialize(graph, format=ox.RdfFormat.N_TRIPLES))
    return path


@pytest.fixture(scope="session")
def local_store(nt_path):
    """The same triples in this process, to compare with pyoxigraph's own serializer."""
    store = ox.Store()
    store.load(path=str(nt_path), format=ox.RdfFormat.N_TRIPLES)
    return store


@pytest.fixture(scope="session")
def runner():
    runner = SparqlRunner(workers=2)
    yield runner
    runner.close()


@pytest.fixture
def sparql_client(app, runner):
    app.extensions["sparql_runner"].close()
    app.extensions["sparql_runner"] = runner
    return app.test_client()


def _workers_started(before: set[int]) -> list:
    return [p for p in multiprocessing.active_children() if p.name == "sparql-worker" and p.pid not in before]


# ---- check_query: lexical, in the parent


@pytest.mark.parametrize(
    "query", UPDATES + ["insert data { <http://x/a> <http://x/b> 1 }", PREFIXES + "DELETE DATA { mix:a mix:b mix:c }"]
)
def test_updates_are_refused_with_the_keyword(query):
    with pytest.raises(QueryRefusedError) as info:
        check_query(query)
    assert info.value.status == 400 and info.value.code == "query_refused"
    assert "updates are refused" in info.value.message
    assert info.value.fields["keyword"] == query.split("\n")[-1].split()[0].upper()
    assert info.value.fields["line"] >= 1


@pytest.mark.parametrize(
    "query",
    [
        "SELECT * { SERVICE <http://example.org/sparql> { ?s ?p ?o } }",
        "select * { service silent <http://example.org/sparql> { ?s ?p ?o } }",
        "SELECT * { ?s ?p ?o . SERVICE ?s { ?a ?b ?c } }",
        "SELECT * { ?s ?p ?o.SERVICE <http://example.org/sparql> {} }",
        "SELECT * { ?s ?p trueSERVICE <http://example.org/sparql> {} }",
        "SELECT * { ?s ?p ?o SERVICESILENT <http://example.org/sparql> {} }",
        "ASK { OPTIONAL {}SERVICE<http://example.org/sparql>{} }",
    ],
)
def test_service_is_refused_wherever_it_hides(query):
    with pytest.raises(QueryRefusedError) as info:
        check_query(query)
    assert info.value.fields["keyword"] == "SERVICE"
    assert "Federated queries are refused" in info.value.message


@pytest.mark.parametrize(
    "query",
    [
        'SELECT ?s WHERE { ?s ?p "customer service" }',
        "SELECT ?s WHERE { ?s ?p '''a\nSERVICE <http://x/> {}''' }",
        "SELECT ?s WHERE { ?s <http://example.org/service> ?o }",
        "SELECT ?s WHERE { ?s ?p ?o } # SERVICE <http://example.org/sparql> {}",
        "PREFIX service: <http://example.org/> SELECT ?service WHERE { ?service service:SERVICE ?o }",
        "PREFIX ex: <http://example.org/> SELECT * WHERE { ?s ?p ex:a.SERVICE }",
    ],
)
def test_service_in_strings_iris_comments_and_names_is_fine(query):
    check_query(query)


def test_a_query_over_the_size_limit_is_refused():
    query = "SELECT * WHERE { ?s ?p ?o } #" + "x" * MAX_QUERY_BYTES
    with pytest.raises(QueryRefusedError) as info:
        check_query(query)
    assert info.value.fields["limit_bytes"] == MAX_QUERY_BYTES


def test_deep_nesting_is_refused_before_it_can_crash_a_parser():
    n = MAX_DEPTH + 1
    with pytest.raises(QueryRefusedError) as info:
        check_query("SELECT * { FILTER(" + "(" * n + "1" + ")" * n + ") }")
    assert info.value.fields["limit_depth"] == MAX_DEPTH
    check_query("SELECT * { FILTER(" + "(" * 100 + "1" + ")" * 100 + ") }")


@pytest.mark.parametrize(
    "query, line", [("", None), ("   \n", None), ("SELEC * { ?s ?p ?o }", 1), (PREFIXES + "{ ?s ?p ?o }", 4)]
)
def test_what_is_not_a_query_is_a_clear_query_error(query, line):
    with pytest.raises(QueryError) as info:
        check_query(query)
    assert info.value.code == "invalid_query"
    assert info.value.fields.get("line") == line


@pytest.mark.parametrize("run", ["ab.cd.", "a-", "'''\\", "<a", "x"])
def test_the_check_reads_100_kb_of_one_repeated_run_and_leaves_it_to_the_parser(run):
    # runs that make a backtracking tokenizer take forever; no keyword, no nesting: nothing to refuse
    query = ("ASK { " + run * MAX_QUERY_BYTES)[:MAX_QUERY_BYTES]
    assert check_query(query) is None


def test_every_query_form_passes_the_check():
    for query in ("ASK {}", "select * {}", "CONSTRUCT WHERE { ?s ?p ?o }", "DESCRIBE <http://x/a>",
                  "BASE <http://x/> PREFIX : <#> SELECT ?s { ?s :p ?o }", "PREFIX ex:<http://x/>ASK{}"):
        check_query(query)


# ---- the runner, with real workers


def test_ask_true_and_false(runner, nt_path):
    assert runner.run(nt_path, PREFIXES + "ASK { mix:Whisk a owl:Class }") == {"head": {}, "boolean": True}
    assert runner.run(nt_path, PREFIXES + "ASK { mix:Hammer a owl:Class }") == {"head": {}, "boolean": False}


def test_select_gives_sparql_json_like_pyoxigraphs_own(runner, nt_path, local_store):
    query = PREFIXES + "SELECT ?c ?label ?unbound WHERE { ?c a owl:Class ; rdfs:label ?label } ORDER BY ?c ?label"
    answer = runner.run(nt_path, query)
    assert answer["head"] == {"vars": ["c", "label", "unbound"]}
    assert answer == json.loads(local_store.query(query).serialize(format=ox.QueryResultsFormat.JSON))
    whisk = [b for b in answer["results"]["bindings"] if b["c"]["value"] == MIX + "Whisk"]
    assert whisk and whisk[0]["c"]["type"] == "uri" and whisk[0]["label"]["type"] == "literal"
    assert "unbound" not in whisk[0] and "truncated" not in answer


def test_typed_literals_and_blank_nodes_match_pyoxigraphs_serializer(runner, nt_path, local_store):
    query = "SELECT ?s ?p ?o WHERE { ?s ?p ?o FILTER(isBlank(?s) || isLiteral(?o)) }"
    answer = runner.run(nt_path, query)
    bindings = answer["results"]["bindings"]
    types = {b["o"]["type"] for b in bindings} | {b["s"]["type"] for b in bindings}
    assert {"bnode", "literal"} <= types
    expected = json.loads(local_store.query(query).serialize(format=ox.QueryResultsFormat.JSON))

    # blank node labels (and so the order of rows) are per store; compare everything else
    def strip(rows):
        return sorted(
            json.dumps({k: (v if v["type"] != "bnode" else "b") for k, v in r.items()}, sort_keys=True) for r in rows
        )

    assert strip(answer["results"]["bindings"]) == strip(expected["results"]["bindings"])


def test_construct_gives_subject_predicate_object_bindings(runner, nt_path):
    answer = runner.run(nt_path, PREFIXES + "CONSTRUCT { ?c a owl:Class } WHERE { ?c a owl:Class . FILTER(isIRI(?c)) }")
    assert answer["head"] == {"vars": ["subject", "predicate", "object"]}
    rows = answer["results"]["bindings"]
    assert len(rows) > 20
    assert all(r["object"] == {"type": "uri", "value": "http://www.w3.org/2002/07/owl#Class"} for r in rows)
    assert {"type": "uri", "value": MIX + "Whisk"} in [r["subject"] for r in rows]


def test_describe_gives_the_resources_triples(runner, nt_path):
    answer = runner.run(nt_path, PREFIXES + "DESCRIBE mix:Whisk")
    rows = answer["results"]["bindings"]
    assert answer["head"]["vars"] == ["subject", "predicate", "object"]
    assert rows and {"type": "uri", "value": MIX + "Whisk"} in [r["subject"] for r in rows]
    assert any(r["predicate"]["value"].endswith("#label") for r in rows)


def test_prefixes_are_needed_and_used(runner, nt_path):
    with_prefix = runner.run(nt_path, PREFIXES + "SELECT ?l WHERE { mix:Whisk rdfs:label ?l }")
    full = runner.run(nt_path, f"SELECT ?l WHERE {{ <{MIX}Whisk> <http://www.w3.org/2000/01/rdf-schema#label> ?l }}")
    assert with_prefix == full and full["results"]["bindings"]
    with pytest.raises(QueryError):
        runner.run(nt_path, "SELECT ?l WHERE { mix:Whisk rdfs:label ?l }")


def test_a_syntax_error_names_its_line_and_column(runner, nt_path):
    with pytest.raises(QueryError) as info:
        runner.run(nt_path, "SELECT ?s\nWHERE {\n  ?s ?p ?o .\n  BIND(1 AS ) .\n  ?s ?p ?o\n}")
    assert info.value.status == 400 and info.value.code == "invalid_query"
    assert info.value.fields["line"] == 4 and info.value.fields["column"] == 13
    assert "line 4" in info.value.message


def test_a_fooled_lexical_check_still_never_reaches_a_service(runner, nt_path):
    # "<?m).SERVICE#>" reads as an IRI to a lexer, but pyoxigraph sees less-than, SERVICE and a comment
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    listener.setblocking(False)  # a connection the worker made would be waiting by the time it answered
    endpoint = f"http://127.0.0.1:{listener.getsockname()[1]}/sparql"
    query = f"SELECT * {{ BIND(2 AS ?m) FILTER(1<?m).SERVICE#>\n<{endpoint}> {{ ?x ?y ?z }} }}"
    check_query(query)  # the lexical check is fooled ...
    try:
        with pytest.raises((QueryError, QueryRefusedError)) as info:  # ... the worker is not
            runner.run(nt_path, query)
        assert info.value.status == 400
        with pytest.raises(BlockingIOError):
            listener.accept()
    finally:
        listener.close()


def test_an_update_that_fools_the_lexical_check_is_still_not_run(runner, nt_path):
    query = "SELECT * { FILTER(?a<'x>') } INSERT DATA { <http://x/a> <http://x/b> 'c' }"
    check_query(query)
    with pytest.raises(QueryError):
        runner.run(nt_path, query)


def test_a_runaway_query_is_cut_off_its_worker_replaced_and_the_next_answered(runner, nt_path):
    runner.run(nt_path, "ASK {}")
    before = _workers_started(set())
    with pytest.raises(QueryTimeoutError) as info:
        runner.run(nt_path, RUNAWAY, timeout_s=1.0)
    assert info.value.status == 422 and info.value.code == "query_timeout"
    assert info.value.fields["limit_s"] == 1.0
    # answered at the kill; the killed process is reaped just after
    after = wait_until(lambda: len(set(before) - set(found := _workers_started(set()))) == 1 and found,
                       "the killed worker being reaped")
    (killed,) = set(before) - set(after)
    assert killed.exitcode == -signal.SIGKILL and len(set(after) - set(before)) == 1, (
        "the worker was not stopped and replaced"
    )
    assert runner.run(nt_path, "ASK { ?s ?p ?o }")["boolean"] is True


def test_a_property_path_over_everything_is_cut_off_too(runner, nt_path):
    with pytest.raises(QueryTimeoutError):
        query = "SELECT (COUNT(*) AS ?n) WHERE { ?a (<x:p>|!<x:p>)* ?b . ?c (<x:p>|!<x:p>)* ?d }"
        runner.run(nt_path, query, timeout_s=1.0)
    assert runner.run(nt_path, "ASK {}")["boolean"] is True


def test_rows_past_max_rows_are_cut_and_flagged(runner, nt_path):
    answer = runner.run(nt_path, "SELECT * WHERE { ?s ?p ?o }", max_rows=5)
    assert len(answer["results"]["bindings"]) == 5 and answer["truncated"] is True
    answer = runner.run(nt_path, "CONSTRUCT WHERE { ?s ?p ?o }", max_rows=7)
    assert len(answer["results"]["bindings"]) == 7 and answer["truncated"] is True
    counted = runner.run(nt_path, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
    count = int(counted["results"]["bindings"][0]["n"]["value"])
    answer = runner.run(nt_path, "SELECT * WHERE { ?s ?p ?o }", max_rows=count)
    assert len(answer["results"]["bindings"]) == count and "truncated" not in answer


def test_a_cartesian_product_streams_its_first_rows_without_evaluating_it_all(runner, nt_path):
    # all of it is 8e9 rows: evaluated whole, it would run into the memory limit or the hang guard
    answer = runner.run(nt_path, "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }", timeout_s=HANG_S, max_rows=100)
    assert len(answer["results"]["bindings"]) == 100 and answer["truncated"] is True


def test_concurrent_queries_from_threads_agree(runner, nt_path, local_store):
    queries = [
        "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }",
        PREFIXES + "SELECT ?l WHERE { mix:Whisk rdfs:label ?l }",
        PREFIXES + "ASK { mix:Whisk a owl:Class }",
    ]
    expected = [json.loads(local_store.query(q).serialize(format=ox.QueryResultsFormat.JSON)) for q in queries]
    results: list = [None] * 24
    failures: list = []

    def ask(i: int) -> None:
        try:
            results[i] = runner.run(nt_path, queries[i % 3])
        except Exception as exc:  # reported below, not lost in the thread
            failures.append(exc)

    threads = [threading.Thread(target=ask, args=(i,)) for i in range(len(results))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert not failures
    assert all(results[i] == expected[i % 3] for i in range(len(results)))


def test_a_changed_file_is_read_again(runner, tmp_path):
    path = tmp_path / "data.nt"
    path.write_text("<http://x/a> <http://x/p> <http://x/b> .\n")
    count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    assert runner.run(path, count)["results"]["bindings"][0]["n"]["value"] == "1"
    path.write_text("<http://x/a> <http://x/p> <http://x/b> .\n<http://x/a> <http://x/p> <http://x/c> .\n")
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 1_000_000_000))
    assert runner.run(path, count)["results"]["bindings"][0]["n"]["value"] == "2"


def test_a_missing_file_is_not_found(runner, tmp_path):
    with pytest.raises(OntologyNotFoundError):
        runner.run(tmp_path / "gone.nt", "ASK {}")


def test_a_broken_file_is_a_server_error_and_the_worker_lives_on(runner, nt_path, tmp_path):
    from mixing_kb.core.errors import MixingError

    broken = tmp_path / "data.nt"
    broken.write_text("<a> <b> .\n")
    with pytest.raises(MixingError) as info:
        runner.run(broken, "ASK {}")
    assert info.value.status == 500 and "could not be loaded" in info.value.message
    assert str(tmp_path) not in info.value.message
    assert runner.run(nt_path, "ASK { ?s ?p ?o }")["boolean"] is True


def test_a_query_that_exhausts_memory_stops_only_its_worker(nt_path):
    small = SparqlRunner(workers=1, memory_limit_mb=512)
    try:
        with pytest.raises(QueryAbortedError) as info:
            small.run(nt_path, "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i } ORDER BY ?a", timeout_s=HANG_S)
        assert info.value.status == 422 and info.value.code == "query_aborted"
        assert "512 MB" in info.value.message
        assert small.run(nt_path, "ASK { ?s ?p ?o }")["boolean"] is True
    finally:
        small.close()


def test_a_worker_killed_from_outside_gives_a_clear_error_never_a_hang(nt_path):
    before = {p.pid for p in multiprocessing.active_children()}
    lone = SparqlRunner(workers=1, spares=0)
    try:
        assert lone.run(nt_path, "ASK {}")["boolean"] is True
        (idle,) = _workers_started(before)
        idle.kill()
        idle.join(5)
        assert lone.run(nt_path, "ASK {}")["boolean"] is True  # an idle death is not the next query's fault

        (busy,) = _workers_started(before | {idle.pid})
        running = cpu_seconds(busy.pid)

        def kill_once_it_runs() -> None:
            wait_until(lambda: cpu_seconds(busy.pid) > running + 0.2, "the runaway query running in its worker")
            busy.kill()

        killer = threading.Thread(target=kill_once_it_runs)
        killer.start()
        with pytest.raises(QueryAbortedError):  # not the timeout: the run ends when its worker dies
            lone.run(nt_path, RUNAWAY, timeout_s=HANG_S)
        killer.join()
        assert lone.run(nt_path, "ASK {}")["boolean"] is True
    finally:
        lone.close()
    assert not _workers_started(before)


def test_close_stops_the_workers_and_a_later_run_starts_fresh_ones(nt_path):
    before = {p.pid for p in multiprocessing.active_children()}
    pool = SparqlRunner(workers=1, spares=0)
    pool.run(nt_path, "ASK {}")
    assert len(_workers_started(before)) == 1
    pool.close()
    assert not _workers_started(before)
    assert pool.run(nt_path, "ASK {}")["boolean"] is True
    pool.close()


# ---- the endpoint (needs the ontology store's "mixing")


def _post(client, body, ontology="mixing"):
    return client.post(f"/api/ontologies/{ontology}/sparql", json=body)


def test_endpoint_select_answers_sparql_json(sparql_client, validate):
    response = _post(sparql_client, {"query": PREFIXES + "SELECT ?l WHERE { mix:Whisk rdfs:label ?l }"})
    assert response.status_code == 200, response.get_json()
    body = response.get_json()
    validate(body, "SparqlResults")
    assert body["head"]["vars"] == ["l"] and body["results"]["bindings"][0]["l"]["value"] == "whisk"


def test_endpoint_ask_and_construct(sparql_client, validate):
    ask = _post(sparql_client, {"query": PREFIXES + "ASK { mix:Whisk a owl:Class }"})
    assert ask.status_code == 200 and ask.get_json() == {"head": {}, "boolean": True}
    validate(ask.get_json(), "SparqlResults")
    construct = _post(sparql_client, {"query": PREFIXES + "CONSTRUCT { mix:Whisk ?p ?o } WHERE { mix:Whisk ?p ?o }"})
    assert construct.status_code == 200
    validate(construct.get_json(), "SparqlResults")
    assert construct.get_json()["head"]["vars"] == ["subject", "predicate", "object"]


def test_endpoint_syntax_error_is_400_invalid_query_with_line(sparql_client, validate):
    response = _post(sparql_client, {"query": "SELECT ?s\nWHERE { ?s ?p }"})
    assert response.status_code == 400
    validate(response.get_json(), "Error")
    error = response.get_json()["error"]
    assert error["code"] == "invalid_query" and error["line"] == 2


@pytest.mark.parametrize("query", UPDATES, ids=[q.split()[0] for q in UPDATES])
def test_endpoint_refuses_every_update(sparql_client, validate, query):
    response = _post(sparql_client, {"query": query})
    assert response.status_code == 400
    validate(response.get_json(), "Error")
    assert response.get_json()["error"]["code"] == "query_refused"


def test_endpoint_refuses_service_but_not_the_word(sparql_client):
    refused = _post(sparql_client, {"query": "SELECT * { SERVICE <http://example.org/sparql> { ?s ?p ?o } }"})
    assert refused.status_code == 400 and refused.get_json()["error"]["code"] == "query_refused"
    fine = _post(sparql_client, {"query": 'SELECT ?s WHERE { ?s ?p ?o FILTER(?o = "service") }'})
    assert fine.status_code == 200 and fine.get_json()["results"]["bindings"] == []


def test_endpoint_cuts_off_a_runaway_query_with_422(sparql_client, validate):
    response = _post(sparql_client, {"query": RUNAWAY, "timeout_s": 1})
    assert response.status_code == 422
    validate(response.get_json(), "Error")
    assert response.get_json()["error"]["code"] == "query_timeout"
    assert response.get_json()["error"]["limit_s"] == 1
    assert _post(sparql_client, {"query": "ASK { ?s ?p ?o }"}).get_json()["boolean"] is True


def test_endpoint_truncates_at_the_configured_max_rows(runner):
    from app import create_app

    app = create_app({"TESTING": True, "SPARQL_MAX_ROWS": 3})
    app.extensions["sparql_runner"] = runner
    body = _post(app.test_client(), {"query": "SELECT * WHERE { ?s ?p ?o }"}).get_json()
    assert len(body["results"]["bindings"]) == 3 and body["truncated"] is True


@pytest.mark.parametrize(
    "body, field",
    [
        ({}, "query"),
        ({"query": ""}, "query"),
        ({"query": 42}, "query"),
        ({"query": "ASK {}", "timeout_s": 0}, "timeout_s"),
        ({"query": "ASK {}", "timeout_s": 11}, "timeout_s"),
        ({"query": "ASK {}", "timeout_s": True}, "timeout_s"),
        ({"query": "ASK {}", "timeout_s": "1"}, "timeout_s"),
        ({"query": "ASK {}", "limit": 5}, "limit"),
    ],
)
def test_endpoint_bad_requests_name_the_field(sparql_client, validate, body, field):
    response = _post(sparql_client, body)
    assert response.status_code == 400
    validate(response.get_json(), "Error")
    assert response.get_json()["error"]["code"] == "invalid_request"
    assert response.get_json()["error"]["field"] == field


def test_endpoint_body_must_be_a_json_object(sparql_client):
    response = sparql_client.post("/api/ontologies/mixing/sparql", data="[1]", content_type="application/json")
    assert response.status_code == 400 and response.get_json()["error"]["code"] == "invalid_request"
    response = sparql_client.post("/api/ontologies/mixing/sparql", data="{", content_type="application/json")
    assert response.status_code == 400 and response.get_json()["error"]["code"] == "invalid_json"


def test_endpoint_unknown_ontology_is_404(sparql_client, validate):
    response = _post(sparql_client, {"query": "ASK {}"}, ontology="no-such-ontology")
    assert response.status_code == 404
    validate(response.get_json(), "Error")
    assert response.get_json()["error"]["code"] == "ontology_not_found"


def test_openapi_documents_the_endpoint(openapi):
    operation = openapi["paths"]["/api/ontologies/{id}/sparql"]["post"]
    assert operation["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/SparqlRequest")
    assert {"200", "400", "404", "422"} <= set(operation["responses"])
    assert "subject, predicate and object" in openapi["components"]["schemas"]["SparqlResults"]["description"]


# ---- admission: waits count in the limit, the excess is refused with 503 busy


def _call(url: str, method: str = "GET", body: dict | None = None) -> tuple[int, dict, dict]:
    """One request to a live server: status, headers, JSON body."""
    import urllib.error
    import urllib.request

    data = json.dumps(body).encode() if body is not None else None
    asked = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(asked, timeout=HANG_S) as response:
            return response.status, dict(response.headers), json.loads(response.read() or b"null")
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), json.loads(exc.read() or b"null")


def _drain(runner: SparqlRunner, threads: list[threading.Thread]) -> None:
    """Stop every worker until the threads' queries have all answered (each close fails the running ones)."""
    for thread in threads:
        while thread.ident is not None and thread.is_alive():
            runner.close()
            thread.join(1)


def test_a_query_that_waited_for_the_only_worker_answers_within_its_limit(nt_path):
    before = {p.pid for p in multiprocessing.active_children()}
    lone = SparqlRunner(workers=1, spares=0)
    out: list = []
    runaway = threading.Thread(target=lambda: out.append(_raised(lone.run, nt_path, RUNAWAY, timeout_s=HANG_S)))
    try:
        lone.run(nt_path, "ASK {}")
        (worker,) = _workers_started(before)
        running = cpu_seconds(worker.pid)
        runaway.start()
        wait_until(lambda: cpu_seconds(worker.pid) > running + 0.2, "the runaway query running in its worker")
        with pytest.raises(QueryTimeoutError) as info:
            lone.run(nt_path, "ASK {}", timeout_s=1.0)
        assert runaway.is_alive() and out == []  # answered while the runaway still held the only worker
        assert info.value.status == 422 and info.value.fields["limit_s"] == 1.0
        assert "waited its whole time limit of 1 s" in info.value.message and info.value.fields["waited_s"] > 0
    finally:
        _drain(lone, [runaway])
    assert isinstance(out[0], QueryAbortedError)


def _raised(call, *args, **kwargs):
    try:
        return call(*args, **kwargs)
    except Exception as exc:
        return exc


def test_saturating_sparql_refuses_the_excess_while_cheap_requests_answer(tmp_path):
    from app import create_app
    from chromium import serve

    app = create_app({
        "INSTANCE_PATH": str(tmp_path / "instance"), "EXPENSIVE_MAX": 4, "SPARQL_WORKERS": 2,
        "SPARQL_WAITING": 2, "SPARQL_WAIT_S": HANG_S, "SPARQL_TIMEOUT_S": HANG_S,
    })
    runner, admission = app.extensions["sparql_runner"], app.extensions["admission"]["sparql"]
    answers: list = []
    with serve(app) as url:
        query = f"{url}/api/ontologies/mixing/sparql"
        assert _call(query, "POST", {"query": "ASK {}"})[0] == 200  # the workers booted

        def attack() -> None:
            answers.append(_call(query, "POST", {"query": RUNAWAY, "timeout_s": HANG_S}))

        clients = [threading.Thread(target=attack) for _ in range(4)]
        try:
            for client in clients[:2]:
                client.start()
            wait_until(lambda: answers or admission.in_use == 2, "two runaways admitted")
            assert answers == []
            for client in clients[2:]:
                client.start()
            wait_until(lambda: answers or admission.queued == 2, "two more queries waiting for a slot")
            status, headers, body = _call(query, "POST", {"query": "ASK {}"})
            assert answers == []  # refused while every admitted query is still running or waiting
            assert status == 503 and body["error"]["code"] == "busy" and body["error"]["kind"] == "sparql"
            assert headers["Retry-After"] == str(body["error"]["retry_after_s"])
            assert "expensive work in all" in body["error"]["message"]
            infer = {"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"}
            status, _, body = _call(f"{url}/api/infer", "POST", infer)
            assert status == 200 and body["rule"]["name"] == "StirLiquidPowder"
            assert _call(f"{url}/api/ontologies/mixing")[0] == 200
            assert answers == [] and admission.in_use == 2 and admission.queued == 2
        finally:
            _drain(runner, clients)
    assert sorted(status for status, _, _ in answers) == [422] * 4  # stopped with their workers, none a 5xx


# ---- parse errors in words


def _grammar_dump(message: str) -> bool:
    """Whether a message shows pyoxigraph's grammar: character ranges such as '\\u{00C0}'..='\\u{00D6}'."""
    return "..=" in message or "\\u{" in message or "[_]" in message


def test_a_parse_error_is_a_short_sentence_with_what_was_expected(runner, nt_path):
    # an unclosed group: pyoxigraph's own message lists about 20 Unicode ranges of name characters
    with pytest.raises(QueryError) as info:
        runner.run(nt_path, "ASK { ?s ?p ?o")
    message, fields = info.value.message, info.value.fields
    assert not _grammar_dump(message), message
    assert len(message) < 200 and "\n" not in message, message
    assert message.startswith("The query does not parse at line 1, column 15"), message
    assert '"}"' in message and '"}"' in fields["expected"]
    assert "a letter" in fields["expected"]  # the ranges of name characters, in words
    assert (fields["line"], fields["column"]) == (1, 15)


def test_an_undeclared_prefix_is_named(runner, nt_path):
    with pytest.raises(QueryError) as info:
        runner.run(nt_path, "SELECT ?l WHERE { mix:Whisk rdfs:label ?l }")
    assert 'the prefix "mix:" is not declared' in info.value.message
    assert not _grammar_dump(info.value.message), info.value.message


def test_a_parse_error_says_what_stands_where_it_stopped(runner, nt_path):
    with pytest.raises(QueryError) as info:
        runner.run(nt_path, "SELECT ?s\nWHERE {\n  ?s ?p ?o .\n  BIND(1 AS ) .\n}")
    assert info.value.fields["found"] == ")"
    assert 'line 4, column 13, at ")"' in info.value.message
    assert {'"?"', '"$"'} <= set(info.value.fields["expected"])  # a variable


def test_endpoint_parse_error_json_carries_the_short_message_and_its_fields(sparql_client, validate):
    response = _post(sparql_client, {"query": "SELECT ?s\nWHERE { ?s ?p ?o"})
    assert response.status_code == 400
    validate(response.get_json(), "Error")
    error = response.get_json()["error"]
    assert error["code"] == "invalid_query"
    assert not _grammar_dump(error["message"]) and len(error["message"]) < 200, error["message"]
    assert error["line"] == 2 and error["column"] == 17
    assert '"}"' in error["expected"] and all(not _grammar_dump(e) for e in error["expected"])
