"""Loading ontologies.

Every syntax by content, the bundled real ontologies, broken and hostile input refused before it can harm.
"""

from __future__ import annotations

import dataclasses
import http.server
import threading
import tracemalloc

import pyhornedowl
import pyoxigraph as ox
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import data_path
from mixing_kb.core.errors import (
    OntologyError,
    OntologyParseError,
    UnsafeInputError,
    UnsupportedFormatError,
    UploadTooLargeError,
)
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.core.ontologies.loading import (
    _PREDICATE_IDS,
    FORMATS,
    MAX_NESTING,
    MAX_TERM_BYTES,
    MAX_XML_ATTRIBUTES,
    MAX_XML_DEPTH,
    MAX_XML_LITERAL_BYTES,
    MAX_XML_NAMESPACES,
    Loaded,
    _blank_depth,
    _read,
    check_readable,
    detect_format,
    load_bytes,
)
from probes import parser_calls
from syntaxes import PREFIXES, in_every_syntax

OWL_CLASS = ox.NamedNode("http://www.w3.org/2002/07/owl#Class")
RDF_TYPE = ox.NamedNode("http://www.w3.org/1999/02/22-rdf-syntax-ns#type")
RDF_HEAD = '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'


def named_classes(triples) -> set[str]:
    return {t.subject.value for t in triples
            if t.predicate == RDF_TYPE and t.object == OWL_CLASS and isinstance(t.subject, ox.NamedNode)}


def canonical(triples) -> set:
    """The triples with blank nodes named by content, so two parses of one graph compare equal."""
    dataset = ox.Dataset(ox.Quad(t.subject, t.predicate, t.object) for t in triples)
    dataset.canonicalize(ox.CanonicalizationAlgorithm.UNSTABLE)
    return {q.triple for q in dataset}


def rdf_value(literal: str, head: str = "") -> bytes:
    """A one-triple RDF/XML document with an optional prolog."""
    return (f'<?xml version="1.0"?>{head}{RDF_HEAD}<rdf:Description rdf:about="http://x.org/s">'
            f"<rdf:value>{literal}</rdf:value></rdf:Description></rdf:RDF>").encode()


@pytest.fixture(scope="module")
def mixing():
    data = DEFAULT_ONTOLOGY.read_bytes()
    return data, load_bytes(data, filename="mixing.owl")


@pytest.fixture(scope="module")
def syntaxes(mixing):
    """The mixing ontology written in every syntax pyoxigraph and py-horned-owl can write."""
    data, loaded = mixing
    return in_every_syntax(data, loaded.triples)


EXTENSION = {"rdfxml": "rdf", "turtle": "ttl", "ntriples": "nt", "n3": "n3", "jsonld": "jsonld", "trig": "trig",
             "owlxml": "owx", "ofn": "ofn", "omn": "omn"}


class CountingServer:
    """An HTTP server on localhost that answers 404 and counts every request it gets."""

    def __init__(self) -> None:
        self.hits: list[str] = []
        hits = self.hits

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                hits.append(self.path)
                self.send_error(404)

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()


@pytest.fixture(scope="module")
def server():
    s = CountingServer()
    yield s
    s.httpd.shutdown()


def test_formats_are_the_nine_syntaxes_and_obo():
    assert set(FORMATS) == {"rdfxml", "turtle", "ntriples", "n3", "jsonld", "trig", "owlxml", "ofn", "omn", "obo"}


@pytest.mark.parametrize("name, fmt, min_classes", [
    ("SOMA-HOME.owl", "ofn", 500),
    ("DUL.owl", "ofn", 70),
    ("general_import.owl", "ofn", 2000),
    ("foodon_siren.owl", "rdfxml", 500),
    ("food_cutting.owl", "rdfxml", 100),
    ("reference/mixing-original.owl", "rdfxml", 50),
])
def test_every_real_ontology_loads_in_its_syntax(name, fmt, min_classes):
    data = data_path("ontologies", *name.split("/")).read_bytes()
    loaded = load_bytes(data, filename=name.split("/")[-1])
    assert loaded.format == fmt
    assert len(loaded.triples) > 1000
    assert len(named_classes(loaded.triples)) >= min_classes
    assert loaded.ontology_iri and loaded.ontology_iri.startswith("http")


def test_foodon_siren_internal_entities_are_expanded():
    loaded = load_bytes(data_path("ontologies", "foodon_siren.owl").read_bytes())
    iris = {t.subject.value for t in loaded.triples if isinstance(t.subject, ox.NamedNode)}
    assert any(iri.startswith("http://purl.obolibrary.org/obo/FOODON_") for iri in iris)
    assert not any("&obo;" in iri for iri in iris)


def test_loaded_is_a_frozen_record_of_a_materialised_list(mixing):
    _, loaded = mixing
    assert isinstance(loaded, Loaded) and isinstance(loaded.triples, list)
    assert all(isinstance(t, ox.Triple) for t in loaded.triples[:10])
    with pytest.raises(dataclasses.FrozenInstanceError):
        loaded.format = "turtle"
    assert loaded.ontology_iri == "http://www.ease-crc.org/ont/mixing"


@pytest.mark.parametrize("fmt", ["rdfxml", "turtle", "ntriples", "n3", "jsonld", "trig"])
def test_every_rdf_syntax_of_one_ontology_gives_the_same_triples(fmt, syntaxes, mixing):
    loaded = load_bytes(syntaxes[fmt], filename=f"mixing.{EXTENSION[fmt]}")
    assert loaded.format == fmt
    assert len(loaded.triples) == len(mixing[1].triples)
    assert canonical(loaded.triples) == canonical(mixing[1].triples)


@pytest.mark.parametrize("fmt", ["owlxml", "ofn", "omn"])
def test_every_owl_syntax_of_one_ontology_gives_the_same_classes(fmt, syntaxes, mixing):
    loaded = load_bytes(syntaxes[fmt], filename=f"mixing.{EXTENSION[fmt]}")
    assert loaded.format == fmt
    assert named_classes(loaded.triples) == named_classes(mixing[1].triples)
    assert loaded.ontology_iri == "http://www.ease-crc.org/ont/mixing"


def test_the_owl_syntaxes_agree_triple_for_triple(syntaxes):
    results = [canonical(load_bytes(syntaxes[fmt]).triples) for fmt in ("owlxml", "ofn", "omn")]
    assert results[0] == results[1] == results[2]


@pytest.mark.parametrize("fmt", list(EXTENSION))
def test_content_wins_over_a_misleading_extension(fmt, syntaxes):
    wrong = {"rdfxml": "x.ttl", "owlxml": "x.json", "ofn": "x.ttl", "omn": "x.rdf", "jsonld": "x.owl"}.get(fmt, "x.owl")
    # pyoxigraph writes N3 as plain Turtle, which is what the content then says it is
    expected = "turtle" if fmt == "n3" else fmt
    assert detect_format(syntaxes[fmt], filename=wrong) == expected
    assert load_bytes(syntaxes[fmt], filename=wrong).format == expected


def test_detect_format_recognises_each_syntax_without_a_name(syntaxes):
    for fmt, data in syntaxes.items():
        assert detect_format(data) == ("turtle" if fmt == "n3" else fmt)
    assert detect_format(b"@prefix : <http://x.org/> .\n{ :a :b :c } => { :d :e :f } .\n") == "n3"
    assert detect_format(b"Prefix: : <http://x.org/>\nOntology: <http://x.org/o>\nClass: :A\n") == "omn"


def test_braces_and_arrows_inside_literals_and_comments_do_not_make_turtle_trig_or_n3():
    data = b'@prefix : <http://x.org/> .\n:a :b "if x => y { }" . # { => }\n'
    assert detect_format(data) == "turtle"
    assert load_bytes(data).format == "turtle"


def test_the_extension_decides_when_the_content_says_nothing():
    data = b"\n<http://x.org/a> <http://x.org/b> [ <http://x.org/c> 1 ] .\n"
    assert load_bytes(data, filename="a.ttl").format == "turtle"


def test_a_wrong_first_guess_falls_back_to_the_family():
    # the first graph block comes after the sniffed head, so it looks like Turtle but is TriG
    filler = "".join(f"<http://x.org/s{i}> <http://x.org/p> {i} .\n" for i in range(700))
    data = ("@prefix : <http://x.org/> .\n" + filler + ":g { :a :b :c }\n").encode()
    assert detect_format(data) == "turtle"
    loaded = load_bytes(data)
    assert loaded.format == "trig"
    assert len(loaded.triples) == 701


@pytest.mark.parametrize("fmt", list(EXTENSION))
def test_a_truncated_file_is_a_parse_error_with_format_and_message(fmt, syntaxes):
    data = syntaxes[fmt]
    cut = data.index(b"http://", len(data) // 2) + 9  # in the middle of an IRI
    with pytest.raises(OntologyParseError) as caught:
        load_bytes(data[:cut], filename=f"x.{EXTENSION[fmt]}")
    error = caught.value
    assert error.status == 422
    assert error.fields["format"] == fmt and fmt in error.fields["tried"]
    assert FORMATS[fmt] in error.message and len(error.message) > 30
    if fmt != "jsonld":  # JSON-LD from pyoxigraph is one line
        assert error.fields["line"] > 1


def test_parse_errors_name_the_line():
    data = b"@prefix : <http://x.org/> .\n:a :b :c .\n:a :b .\n"
    with pytest.raises(OntologyParseError) as caught:
        load_bytes(data)
    assert caught.value.fields["line"] == 3 and "line 3" in caught.value.message


@pytest.mark.parametrize("data, expected", [
    (bytes(range(256)) * 8, "binary"),
    (b"\x1f\x8b\x08\x00" + bytes(200), "gzip"),
    ("@prefix : <http://x.org/> . :a :b \"caf\xe9\" .".encode("latin-1"), "not UTF-8"),
    ("@prefix : <http://x.org/> . :a :b :c .".encode("utf-16"), "UTF-16"),
    (b"Dear reader, this is a letter and not an ontology.\n", "none of the syntaxes"),
    (b"<!DOCTYPE html><html><body>Not found</body></html>", "HTML"),
    (b"<?xml version='1.0'?><note><to>you</to></note>", "neither RDF/XML nor OWL/XML"),
])
def test_what_is_not_an_ontology_is_unsupported(data, expected):
    with pytest.raises(UnsupportedFormatError) as caught:
        load_bytes(data)
    assert caught.value.status == 415
    assert expected in caught.value.message


@pytest.mark.parametrize("data", [b"", b"  \n\t\n"])
def test_an_empty_file_is_refused_plainly(data):
    with pytest.raises(OntologyParseError, match="empty"):
        load_bytes(data, filename="x.owl")


@pytest.mark.parametrize("data", [
    b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n# nothing else\n",
    RDF_HEAD.encode() + b"</rdf:RDF>",
    b'{"title": "not linked data"}',
])
def test_a_file_that_holds_nothing_says_so(data):
    with pytest.raises(OntologyParseError, match="holds nothing"):
        load_bytes(data, filename="x.json")


def billion_laughs(use: str = "&lol9;") -> bytes:
    entities = '<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{i} "{("&lol" + ("" if i == 1 else str(i - 1)) + ";") * 10}">' for i in range(1, 10)
    )
    return rdf_value(use, f"<!DOCTYPE rdf:RDF [{entities}]>")


def test_the_billion_laughs_are_refused_before_parsing_in_bounded_memory():
    data = billion_laughs()
    assert len(data) < 1200
    tracemalloc.start()
    try:
        with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
            load_bytes(data, filename="laughs.owl")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert parsers == [] and peak < 2**20, f"{parsers}, {peak / 2**20:.1f} MB"  # expanded, the text is 3 GB
    assert caught.value.fields["reason"] == "entity_expansion"
    assert "entity" in caught.value.message and caught.value.fields["format"] == "rdfxml"


def test_many_references_to_one_large_entity_are_refused():
    data = rdf_value("&big;" * 200, f'<!DOCTYPE rdf:RDF [<!ENTITY big "{"x" * 60000}">]>')
    with pytest.raises(UnsafeInputError, match="referenced so often"):
        load_bytes(data)


def test_entity_cycles_are_refused():
    data = rdf_value("&a;", '<!DOCTYPE rdf:RDF [<!ENTITY a "x&b;"><!ENTITY b "y&a;">]>')
    with pytest.raises(UnsafeInputError, match="refers to itself"):
        load_bytes(data)


def test_parameter_entities_are_refused():
    data = rdf_value("x", '<!DOCTYPE rdf:RDF [<!ENTITY % p "<!ENTITY q \'x\'>"> %p;]>')
    with pytest.raises(UnsafeInputError) as caught:
        load_bytes(data)
    assert caught.value.fields["reason"] == "parameter_entity"


def test_small_nested_internal_entities_expand_like_xml_says():
    data = rdf_value("&b;z &amp; &#38;", '<!DOCTYPE rdf:RDF [<!ENTITY a "http://x.org/"><!ENTITY b "&a;y#">]>')
    (triple,) = load_bytes(data).triples
    assert triple.object.value == "http://x.org/y#z & &"


def test_references_in_cdata_stay_as_written():
    data = rdf_value("<![CDATA[&a;]]>", '<!DOCTYPE rdf:RDF [<!ENTITY a "http://x.org/">]>')
    (triple,) = load_bytes(data).triples
    assert triple.object.value == "&a;"


def test_an_external_entity_on_disk_is_refused_and_not_read(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    for target in ("file:///etc/passwd", secret.as_uri()):
        data = rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "{target}">]>')
        with pytest.raises(UnsafeInputError) as caught:
            load_bytes(data)
        assert caught.value.fields["reason"] == "external_entity"
        assert target in caught.value.message
        assert "TOP-SECRET" not in str(caught.value.to_dict()) and "root:" not in caught.value.message


def test_external_entities_and_dtds_are_refused_and_never_fetched(server):
    cases = [
        ("external_entity", rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "{server.url}/entity">]>')),
        ("external_entity",
         rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x PUBLIC "-//X//EN" "{server.url}/public">]>')),
        ("external_dtd", rdf_value("x", f'<!DOCTYPE rdf:RDF SYSTEM "{server.url}/x.dtd">')),
        ("external_dtd", rdf_value("x", f'<!DOCTYPE rdf:RDF PUBLIC "-//X//DTD//EN" "{server.url}/y.dtd">')),
        ("external_dtd", (f'<?xml version="1.0"?><!DOCTYPE Ontology SYSTEM "{server.url}/owl.dtd">'
                          '<Ontology xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/o"/>').encode()),
    ]
    for reason, data in cases:
        with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
            load_bytes(data)
        assert caught.value.fields["reason"] == reason
        assert parsers == [], "the document reached a parser"
    assert server.hits == []


def test_imports_are_listed_but_never_fetched(server):
    target = f"{server.url}/imported.owl"
    documents = {
        "rdfxml": (f'{RDF_HEAD[:-1]} xmlns:owl="http://www.w3.org/2002/07/owl#"><owl:Ontology rdf:about="http://x.org/o">'
                   f'<owl:imports rdf:resource="{target}"/></owl:Ontology></rdf:RDF>'),
        "turtle": "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
                  f"<http://x.org/o> a owl:Ontology ; owl:imports <{target}> .",
        "jsonld": ('{"@id": "http://x.org/o", "@type": "http://www.w3.org/2002/07/owl#Ontology", '
                   f'"http://www.w3.org/2002/07/owl#imports": {{"@id": "{target}"}}}}'),
        "ofn": f"Prefix(:=<http://x.org/>)\nOntology(<http://x.org/o>\nImport(<{target}>)\nDeclaration(Class(:A))\n)",
        "omn": f"Prefix: : <http://x.org/>\nOntology: <http://x.org/o>\nImport: <{target}>\nClass: :A\n",
        "owlxml": ('<?xml version="1.0"?><Ontology xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/o">'
                   f'<Import>{target}</Import><Declaration><Class IRI="http://x.org/A"/></Declaration></Ontology>'),
    }
    for fmt, text in documents.items():
        loaded = load_bytes(text.encode())
        assert loaded.format == fmt
        assert loaded.imports == [target] and loaded.ontology_iri == "http://x.org/o"
    assert server.hits == []


def test_soma_home_lists_its_import_and_loads_without_it():
    loaded = load_bytes(data_path("ontologies", "SOMA-HOME.owl").read_bytes(), filename="SOMA-HOME.owl")
    assert loaded.imports == ["http://www.ease-crc.org/ont/SOMA-ALL.owl"]
    assert loaded.ontology_iri == "http://www.ease-crc.org/ont/SOMA-HOME.owl"


def test_a_remote_json_ld_context_is_refused_and_never_fetched(server):
    data = f'{{"@context": "{server.url}/context.jsonld", "@id": "http://x.org/s", "p": 1}}'.encode()
    with pytest.raises(UnsafeInputError) as caught:
        load_bytes(data)
    assert caught.value.fields["reason"] == "remote_context"
    assert server.hits == []


DEPTH = 5000  # far past MAX_NESTING, and deep enough to crash py-horned-owl without the check
DEEP = {
    "ofn": "Prefix(:=<http://x.org/>) Ontology(<http://x.org/o> SubClassOf(:A " + "ObjectIntersectionOf(:B " * DEPTH
           + ":C" + ")" * DEPTH + "))",
    "omn": "Prefix: : <http://x.org/>\nOntology: <http://x.org/o>\nObjectProperty: :p\nClass: :A\n SubClassOf: "
           + ":p some " * DEPTH + ":C\n",
    "owlxml": '<?xml version="1.0"?><Ontology xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/o">'
              '<SubClassOf><Class IRI="http://x.org/A"/>'
              + '<ObjectIntersectionOf><Class IRI="http://x.org/B"/>' * DEPTH
              + '<Class IRI="http://x.org/C"/>' + "</ObjectIntersectionOf>" * DEPTH + "</SubClassOf></Ontology>",
    "jsonld": '{"@id": "http://x.org/s", "http://x.org/p": ' + '{"http://x.org/p": ' * DEPTH + "1" + "}" * DEPTH + "}",
    "rdfxml": RDF_HEAD[:-1] + ' xmlns:e="http://x.org/"><rdf:Description rdf:about="http://x.org/s">'
              + "<e:p><rdf:Description>" * DEPTH + "<e:q>1</e:q>" + "</rdf:Description></e:p>" * DEPTH
              + "</rdf:Description></rdf:RDF>",
}


@pytest.mark.parametrize("fmt", list(DEEP))
def test_deep_nesting_is_refused_before_parsing_instead_of_crashing(fmt):
    with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
        load_bytes(DEEP[fmt].encode())
    assert parsers == [], "the document reached a parser"
    assert caught.value.fields["reason"] == "nesting" and caught.value.fields["format"] == fmt
    # RDF/XML is held to libxml2's depth (pyoxigraph only slows down); the rest to MAX_NESTING.
    limit = MAX_XML_DEPTH if fmt == "rdfxml" else MAX_NESTING
    assert caught.value.fields["limit_depth"] == limit and str(limit) in caught.value.message


def test_nesting_within_the_limit_loads():
    depth = MAX_NESTING // 2 - 2
    text = ("Prefix(:=<http://x.org/>) Ontology(<http://x.org/o> SubClassOf(:A " + "ObjectIntersectionOf(:B " * depth
            + ":C" + ")" * depth + "))")
    assert load_bytes(text.encode()).format == "ofn"


def test_relative_iris_resolve_against_a_base_that_is_never_fetched():
    data = (RDF_HEAD + '<rdf:Description rdf:about="#a"><rdf:value>1</rdf:value></rdf:Description></rdf:RDF>').encode()
    (triple,) = load_bytes(data).triples
    assert triple.subject.value.endswith("#a") and ".invalid/" in triple.subject.value


def test_prefixes_are_reported_where_the_parser_gives_them(syntaxes):
    assert load_bytes(syntaxes["turtle"]).prefixes["mix"] == PREFIXES["mix"]
    assert load_bytes(data_path("ontologies", "DUL.owl").read_bytes()).prefixes["dc"] == "http://purl.org/dc/elements/1.1/"
    assert "rdf" in load_bytes(DEFAULT_ONTOLOGY.read_bytes()).prefixes


def test_a_utf8_byte_order_mark_is_accepted(syntaxes):
    assert load_bytes(b"\xef\xbb\xbf" + syntaxes["turtle"]).format == "turtle"
    assert load_bytes(b"\xef\xbb\xbf" + syntaxes["ofn"]).format == "ofn"


SMALL_TURTLE = b"""@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix : <http://x.org/o#> .
<http://x.org/o> a owl:Ontology ; owl:imports <http://x.org/other> .
:A a owl:Class ; rdfs:label "A class"@en ;
   rdfs:subClassOf [ a owl:Restriction ; owl:onProperty :p ; owl:someValuesFrom :B ] .
:B a owl:Class ; rdfs:subClassOf [ owl:intersectionOf ( :A [ owl:complementOf :C ] ) ] .
:C a owl:Class . :p a owl:ObjectProperty . :a a owl:NamedIndividual , :A .
"""


def small_syntaxes() -> dict[str, bytes]:
    triples = load_bytes(SMALL_TURTLE).triples
    out = {
        "turtle": SMALL_TURTLE,
        "rdfxml": ox.serialize(triples, format=ox.RdfFormat.RDF_XML),
        "ntriples": ox.serialize(triples, format=ox.RdfFormat.N_TRIPLES),
        "jsonld": ox.serialize(triples, format=ox.RdfFormat.JSON_LD),
        "trig": b"@prefix : <http://x.org/o#> .\n:g { :a :b :c . :d :e ( 1 2 ) }\n",
        "n3": b"@prefix : <http://x.org/o#> .\n{ :a :b :c } => { :d :e :f } .\n:a :b :c .\n",
        "entities": rdf_value("&b;x", '<!DOCTYPE rdf:RDF [<!ENTITY a "http://x.org/"><!ENTITY b "&a;y#">]>'),
    }
    ontology = pyhornedowl.open_ontology_from_string(out["rdfxml"].decode(), "rdf")
    for fmt, name in (("owlxml", "owx"), ("ofn", "ofn"), ("omn", "omn")):
        out[fmt] = ontology.save_to_string(name).encode()
    return out


SMALL = small_syntaxes()


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(sorted(SMALL)), st.integers(0, 10**6), st.integers(0, 10**6), st.binary(max_size=12))
def test_any_damage_to_a_file_gives_triples_or_a_clear_refusal(fmt, a, b, junk):
    data = SMALL[fmt]
    i, j = sorted((a % (len(data) + 1), b % (len(data) + 1)))
    damaged = data[:i] + junk + data[j:]
    try:
        loaded = load_bytes(damaged)
    except OntologyError as exc:
        assert exc.status in (415, 422) and exc.message.endswith(".")
    else:
        assert loaded.format in FORMATS and loaded.triples


def test_blank_node_labels_that_n_triples_cannot_hold_are_renamed_so_the_stored_copy_reads_back():
    # an rdf:nodeID may end in '.', a JSON-LD blank node id may be any string; N-Triples allows neither
    rdfxml = (b'<?xml version="1.0"?><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
              b'xmlns:p="http://x.org/p#"><rdf:Description rdf:about="http://x.org/a"><p:q rdf:nodeID="b."/>'
              b'</rdf:Description><rdf:Description rdf:nodeID="b."><p:r>1</p:r></rdf:Description></rdf:RDF>')
    jsonld = (b'[{"@id": "http://x.org/a", "http://x.org/p#q": [{"@id": "_:b:c"}]},'
              b' {"@id": "_:b:c", "http://x.org/p#r": [{"@value": "1"}]}]')
    for data, fmt in ((rdfxml, "rdfxml"), (jsonld, "jsonld")):
        loaded = load_bytes(data)
        assert loaded.format == fmt
        triples = loaded.triples  # read back from the stored copy, N-Triples
        assert len(triples) == 2
        q = next(t for t in triples if t.predicate.value == "http://x.org/p#q")
        r = next(t for t in triples if t.predicate.value == "http://x.org/p#r")
        assert isinstance(q.object, ox.BlankNode) and q.object == r.subject, "still one blank node"


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_any_bytes_give_triples_or_a_clear_refusal(data):
    try:
        load_bytes(data, filename="upload.owl")
    except OntologyError as exc:
        assert exc.status in (415, 422) and exc.message


def test_lang_string_literals_without_a_language_are_kept_readable():
    # The published mixing ontology types some labels rdf:langString with no language (OWL API does this);
    # N-Triples and SPARQL refuse such literals, so the stored copy must hold plain strings instead.
    loaded = load_bytes(data_path("ontologies", "reference", "mixing-original.owl").read_bytes(), filename="mixing.owl")
    text = ox.serialize(loaded.triples, format=ox.RdfFormat.N_TRIPLES)
    again = list(ox.parse(text, format=ox.RdfFormat.N_TRIPLES))
    assert len(again) == len(loaded.triples)
    labels = {t.object.value for t in loaded.triples if t.predicate.value.endswith("#label")}
    assert "whirlstorm then horizontal" in labels


OBO = b"""format-version: 1.2
ontology: food

[Term]
id: FOOD:0000001
name: food

[Term]
id: FOOD:0000002
name: dairy food
is_a: FOOD:0000001 ! food
synonym: "dairy product" EXACT []
"""


@pytest.mark.parametrize("filename", ["food.obo", "food.owl", None])
def test_obo_flat_files_load_by_content(filename):
    loaded = load_bytes(OBO, filename=filename)
    assert loaded.format == "obo"
    subclass = [t for t in loaded.triples if t.predicate.value.endswith("#subClassOf")]
    pairs = [(t.subject.value.rsplit("/", 1)[-1], t.object.value.rsplit("/", 1)[-1]) for t in subclass]
    assert pairs == [("FOOD_0000002", "FOOD_0000001")]


def test_broken_obo_is_a_clear_parse_error():
    from mixing_kb.core.errors import OntologyParseError

    with pytest.raises(OntologyParseError) as info:
        load_bytes(OBO.replace(b"[Term]\nid: FOOD:0000002", b"[Term\nid FOOD:0000002"), filename="food.obo")
    assert info.value.fields["format"] == "obo"


MANCHESTER = "Prefix: : <http://x.org/o#>\nOntology: <http://x.org/o>\nClass: :A\n\n# General axioms\n{block}\n"
LABEL = 'AnnotationAssertion(<http://www.w3.org/2000/01/rdf-schema#label> <http://x.org/o#A> "a")'


def test_a_manchester_general_axioms_block_loads_its_axioms():
    loaded = load_bytes(MANCHESTER.format(block=LABEL).encode())
    assert loaded.format == "omn"
    assert [t.object.value for t in loaded.triples if t.predicate.value.endswith("#label")] == ["a"]


@pytest.mark.parametrize("block, line", [
    ("AnnotationAssertion(<http://ww", 6),
    (LABEL + "\nClass: :B", 7),
    ('AnnotationAssertion(rdfs:label :A "a")', 6),
])
def test_a_broken_manchester_general_axioms_block_is_refused_not_dropped(block, line):
    # py-horned-owl alone skips such a block with a warning on stderr and loads the rest
    with pytest.raises(OntologyParseError) as caught:
        load_bytes(MANCHESTER.format(block=block).encode(), filename="x.omn")
    error = caught.value
    assert error.fields["format"] == "omn" and error.fields["line"] == line
    assert "General axioms" in error.message and f"line {line}" in error.message


def _chain(depth: int, *, cycle: bool = False) -> bytes:
    """N-Triples of a restriction whose filler is a restriction, depth times: nesting without brackets."""
    owl = "http://www.w3.org/2002/07/owl#"
    lines = ["<http://x.org/A> <http://www.w3.org/2000/01/rdf-schema#subClassOf> _:b0 ."]
    for i in range(depth + 1):
        filler = "_:b0" if cycle and i == depth else f"_:b{i + 1}" if i < depth else "<http://x.org/A>"
        lines += [f"_:b{i} <{owl}onProperty> <http://x.org/p> .", f"_:b{i} <{owl}someValuesFrom> {filler} ."]
    return "\n".join(lines).encode()


def test_blank_node_nesting_without_brackets_is_refused_past_the_limit():
    assert load_bytes(_chain(MAX_NESTING)).format == "ntriples"
    assert load_bytes(_chain(5, cycle=True)).triples  # a cycle of blank nodes ends the walk
    with pytest.raises(UnsafeInputError) as caught:
        load_bytes(_chain(20_000))
    assert caught.value.fields["reason"] == "nesting" and caught.value.fields["limit_depth"] == MAX_NESTING
    assert "20000 levels" in caught.value.message


def _exact_depth(lines: list[str]) -> int:
    """The nesting of blank nodes counted by the exact walk, over the links of the lines in their order."""
    chains: dict[bytes, list[tuple[bytes, bool]]] = {}
    for line in dict.fromkeys(lines):
        s, p, o = line.encode().split(b" ", 2)
        if s.startswith(b"_:") and o.startswith(b"_:"):
            chains.setdefault(s, []).append((o[:-2], p != f"<{RDF}rest>".encode()))
    return _blank_depth(chains)


@settings(max_examples=80, deadline=None)
@given(st.randoms(use_true_random=False))
def test_nesting_is_refused_exactly_when_the_exact_walk_finds_it_too_deep(rng):
    """Chains of blank nodes near the limit, by triples the graph reads and by others, with cycles and lists:
    the quick bound that spares most files the exact walk refuses what the walk refuses, and only that."""
    predicates = [f"<{RDF}rest>", f"<{RDF}first>", "<http://www.w3.org/2002/07/owl#someValuesFrom>",
                  "<http://x.org/other>"]
    lines = []
    for _ in range(rng.randint(1, 4)):
        length, start = rng.randint(1, 2 * MAX_NESTING), rng.randrange(1000)
        lines += [f"_:n{start + i} {rng.choice(predicates)} _:n{start + i + 1} ." for i in range(length)]
    for _ in range(rng.randint(0, 40)):  # links across the chains, some back along them
        lines.append(f"_:n{rng.randrange(1100)} {rng.choice(predicates)} _:n{rng.randrange(1100)} .")
    rng.shuffle(lines)
    exact = _exact_depth(lines)
    data = ("\n".join(lines) + "\n").encode()
    if exact > MAX_NESTING:
        with pytest.raises(UnsafeInputError) as refused:
            load_bytes(data)
        assert refused.value.fields["reason"] == "nesting" and f"{exact} levels" in refused.value.message
    else:
        assert load_bytes(data).format == "ntriples"


def test_a_long_list_is_one_level_however_long():
    rdf = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
    cells = "\n".join(
        f"_:l{i} <{rdf}first> <http://x.org/C{i}> .\n_:l{i} <{rdf}rest> _:l{i + 1} ." for i in range(5000)
    )
    data = (
        f"<http://x.org/U> <http://www.w3.org/2002/07/owl#unionOf> _:l0 .\n{cells}\n"
        f"_:l5000 <{rdf}rest> <{rdf}nil> .\n"
    )
    assert len(load_bytes(data.encode()).triples) == 10_002


# ---- shapes the parsers read in more than linear time, tokens longer than they hold

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
MiB = 1024 * 1024


def attributes_on_one_element(count: int) -> bytes:
    """RDF/XML with one element of count attributes, rdf:about among them."""
    attributes = " ".join(f'ex:a{i}="v{i}"' for i in range(count - 1))
    return (f'<rdf:RDF xmlns:rdf="{RDF}" xmlns:ex="http://x.org/">\n\n'
            f'<rdf:Description rdf:about="http://x.org/s" {attributes}/></rdf:RDF>').encode()


def test_an_element_with_too_many_attributes_is_refused_before_parsing_naming_its_line():
    with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
        load_bytes(attributes_on_one_element(MAX_XML_ATTRIBUTES + 1))
    assert not parsers
    error = caught.value
    assert error.fields["reason"] == "attributes" and error.fields["limit"] == MAX_XML_ATTRIBUTES
    assert error.fields["line"] == 3 and "line 3" in error.message
    assert f"more than {MAX_XML_ATTRIBUTES} attributes" in error.message
    assert len(load_bytes(attributes_on_one_element(MAX_XML_ATTRIBUTES)).triples) == MAX_XML_ATTRIBUTES - 1


def test_attributes_are_counted_per_element_not_over_the_file():
    each = MAX_XML_ATTRIBUTES * 3 // 5  # three elements: more than the limit together, within it each
    elements = "".join(
        f'<rdf:Description rdf:about="http://x.org/s{k}" ' + " ".join(f'ex:a{i}="v{i}"' for i in range(each - 1)) + "/>"
        for k in range(3))
    data = f'<rdf:RDF xmlns:rdf="{RDF}" xmlns:ex="http://x.org/">{elements}</rdf:RDF>'.encode()
    assert len(load_bytes(data).triples) == 3 * (each - 1)


def test_namespace_declarations_count_as_attributes_of_their_element():
    declarations = "".join(f' xmlns:p{i}="http://x.org/{i}#"' for i in range(MAX_XML_ATTRIBUTES))
    data = f'<rdf:RDF xmlns:rdf="{RDF}"{declarations}><rdf:Description rdf:about="http://x.org/s"/></rdf:RDF>'
    with pytest.raises(UnsafeInputError) as caught:
        load_bytes(data.encode())
    assert caught.value.fields["reason"] == "attributes" and caught.value.fields["line"] == 1


def test_equals_signs_in_text_are_not_attributes():
    text = "a=b " * (MAX_XML_ATTRIBUTES * 2)
    (triple,) = load_bytes(rdf_value(text)).triples
    assert triple.object.value == text


def nested_scopes(levels: int, per_level: int) -> bytes:
    """RDF/XML nesting levels descriptions, each declaring per_level namespaces, all in scope at the bottom."""
    def declare(level):
        return "".join(f' xmlns:n{level}x{i}="http://x.org/{level}/{i}#"' for i in range(per_level))

    opening = "".join(f'<rdf:Description{declare(k)} rdf:about="http://x.org/s{k}"><rdf:value>' for k in range(levels))
    closing = "</rdf:value></rdf:Description>" * levels
    return f'<rdf:RDF xmlns:rdf="{RDF}">{opening}<rdf:Description rdf:about="http://x.org/end"/>{closing}</rdf:RDF>'.encode()


def test_too_many_namespaces_in_scope_at_once_are_refused_before_parsing():
    per_level = 50
    levels = MAX_XML_NAMESPACES // per_level + 1
    with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
        load_bytes(nested_scopes(levels, per_level))
    assert not parsers
    assert caught.value.fields == {"format": "rdfxml", "reason": "namespaces", "limit": MAX_XML_NAMESPACES}
    assert str(levels * per_level + 1) in caught.value.message  # rdf: as well


def test_many_namespaces_each_in_a_small_scope_load():
    count = MAX_XML_NAMESPACES * 3
    body = "".join(f'<rdf:Description xmlns:q="http://x.org/q{i}#" rdf:about="http://x.org/s{i}"><q:p>v</q:p>'
                   "</rdf:Description>" for i in range(count))
    loaded = load_bytes(f'<rdf:RDF xmlns:rdf="{RDF}">{body}</rdf:RDF>'.encode())
    assert {t.predicate.value for t in loaded.triples} == {f"http://x.org/q{i}#p" for i in range(count)}
    assert len(load_bytes(nested_scopes(MAX_XML_NAMESPACES // 50, 49)).triples) == MAX_XML_NAMESPACES // 50


def xml_literal(declarations: int, elements: int) -> bytes:
    names = "".join(f' xmlns:p{i}="http://x.org/{i}#"' for i in range(declarations))
    return (f'<rdf:RDF xmlns:rdf="{RDF}" xmlns:ex="http://x.org/"{names}><rdf:Description rdf:about="http://x.org/s">'
            f'<ex:p rdf:parseType="Literal">{"<b/>" * elements}</ex:p></rdf:Description></rdf:RDF>').encode()


def test_an_xml_literal_that_would_copy_its_namespaces_into_gigabytes_is_refused_before_parsing():
    data = xml_literal(900, 5000)  # 27 KB of declarations copied onto each of 5000 elements: some 130 MB
    assert len(data) < 100_000
    with parser_calls() as parsers, pytest.raises(UnsafeInputError) as caught:
        load_bytes(data)
    assert not parsers
    assert caught.value.fields == {"format": "rdfxml", "reason": "xml_literal", "limit_bytes": MAX_XML_LITERAL_BYTES}


def test_a_small_xml_literal_keeps_its_namespaces():
    (triple,) = load_bytes(xml_literal(3, 2)).triples
    assert triple.object.datatype.value == RDF + "XMLLiteral"
    assert triple.object.value.count("<b ") == 2 and triple.object.value.count('xmlns:p2="http://x.org/2#"') == 2


TOO_LONG = 17 * MiB  # over pyoxigraph's 16 MiB buffer
LONG_TOKENS = {
    "turtle literal": ("x.ttl", lambda n: b'@prefix ex: <http://x.org/> .\nex:s ex:p "' + b"a" * n + b'" .\n'),
    "turtle IRI": ("x.ttl", lambda n: b"@prefix ex: <http://x.org/> .\nex:s ex:p <http://x.org/" + b"a" * n + b"> .\n"),
    "turtle prefixed name": ("x.ttl", lambda n: b"@prefix ex: <http://x.org/> .\nex:s ex:p ex:" + b"a" * n + b" .\n"),
    "turtle blank node": ("x.ttl", lambda n: b"@prefix ex: <http://x.org/> .\n_:" + b"b" * n + b" ex:p ex:o .\n"),
    "N-Triples literal": ("x.nt", lambda n: b'<http://x.org/s> <http://x.org/p> "' + b"a" * n + b'" .\n'),
    "JSON-LD literal": ("x.jsonld", lambda n: b'{"@id": "http://x.org/s", "http://x.org/p": "' + b"a" * n + b'"}'),
    "JSON-LD IRI": ("x.jsonld", lambda n: b'{"@id": "http://x.org/' + b"a" * n + b'", "http://x.org/p": "v"}'),
}


@pytest.mark.parametrize("kind", list(LONG_TOKENS))
def test_a_token_longer_than_the_parser_holds_is_413_not_a_memory_error(kind):
    name, make = LONG_TOKENS[kind]
    with pytest.raises(UploadTooLargeError) as caught:
        load_bytes(make(TOO_LONG), filename=name)
    error = caught.value
    assert error.status == 413 and error.fields["reason"] == "token_too_long"
    assert error.fields["limit_bytes"] == 16 * MiB and "16 MiB" in error.message


def test_an_rdf_xml_attribute_longer_than_libxml2_reads_is_413():
    data = f'<rdf:RDF xmlns:rdf="{RDF}"><rdf:Description rdf:about="http://x.org/{"a" * 11_000_000}"/></rdf:RDF>'
    with pytest.raises(UploadTooLargeError) as caught:
        load_bytes(data.encode())
    assert caught.value.fields["reason"] == "token_too_long" and caught.value.fields["line"] == 1
    assert "XML_PARSE_HUGE" not in caught.value.message


def test_long_manchester_names_and_many_entities_still_read_the_same():
    name = "a" * 200_000
    loaded = load_bytes(f"Prefix: ex: <http://x.org/>\nOntology: <http://x.org/o>\nClass: ex:{name}\n".encode())
    assert named_classes(loaded.triples) == {"http://x.org/" + name}
    entities = "".join(f'<!ENTITY e{i} "v{i}">' for i in range(3000))
    body = "".join(f'<rdf:Description rdf:about="http://x.org/s{i}"><rdf:value>&e{i}; &amp; &#38;</rdf:value>'
                   "</rdf:Description>" for i in range(3000))
    loaded = load_bytes(f'<?xml version="1.0"?><!DOCTYPE rdf:RDF [{entities}]><rdf:RDF xmlns:rdf="{RDF}">{body}'
                        "</rdf:RDF>".encode())
    assert {(t.subject.value, t.object.value) for t in loaded.triples} == {
        (f"http://x.org/s{i}", f"v{i} & &") for i in range(3000)}


@pytest.mark.parametrize("opener", ["<!--", "<?x ", "<!DOCTYPE x ["])
def test_a_head_full_of_unclosed_markup_is_still_told_apart(opener):
    with pytest.raises(UnsupportedFormatError):
        detect_format(b'<?xml version="1.0"?>' + opener.encode() * 5000)


def write_ntriples(path, triples) -> None:
    with open(path, "wb") as f:
        ox.serialize(triples, f, ox.RdfFormat.N_TRIPLES)


S, P = ox.NamedNode("http://x.org/s"), ox.NamedNode("http://x.org/p")


@pytest.mark.parametrize("obj, role, size", [
    (ox.Literal("\x01" * (MAX_TERM_BYTES // 6 + 1)), "object", 6 * (MAX_TERM_BYTES // 6 + 1) + 2),  # as \u0001
    (ox.Literal("é" * (MAX_TERM_BYTES // 2), language="fr"), "object", MAX_TERM_BYTES + 2),
    (ox.NamedNode("http://x.org/" + "a" * MAX_TERM_BYTES), "object", MAX_TERM_BYTES + 15),
])
def test_a_triple_too_long_to_read_back_is_refused_naming_its_term(tmp_path, obj, role, size):
    triples = [ox.Triple(S, P, ox.Literal("short"))] * 3 + [ox.Triple(S, P, obj), ox.Triple(S, P, S)]
    write_ntriples(tmp_path / "data.nt", triples)
    with pytest.raises(UploadTooLargeError) as caught:
        check_readable((tmp_path / "data.nt").read_bytes())
    error = caught.value
    assert error.fields["reason"] == "term_too_long" and error.fields["term"] == role
    assert error.fields["term_bytes"] == size and error.fields["limit_bytes"] == MAX_TERM_BYTES
    assert f"{size:,} bytes" in error.message and "<http://x.org/s>" in error.message


def test_a_blank_node_subject_too_long_is_named_as_such(tmp_path):
    triples = [ox.Triple(ox.BlankNode("b" * MAX_TERM_BYTES), P, S)]
    write_ntriples(tmp_path / "data.nt", triples)
    with pytest.raises(UploadTooLargeError) as caught:
        check_readable((tmp_path / "data.nt").read_bytes())
    assert caught.value.fields["term"] == "subject" and caught.value.fields["term_bytes"] == MAX_TERM_BYTES + 2
    assert "blank node" in caught.value.message


def test_a_triple_just_within_the_limit_is_readable_and_reads_back(tmp_path):
    # the line: <http://x.org/s> <http://x.org/p> "…" . with the literal filling it to the limit
    value = "\x01" + "a" * (MAX_TERM_BYTES - len('<http://x.org/s> <http://x.org/p> "\\u0001" .'))
    triples = [ox.Triple(S, P, ox.Literal(value)), ox.Triple(S, P, S)]
    write_ntriples(tmp_path / "data.nt", triples)
    assert max(len(line) for line in (tmp_path / "data.nt").read_bytes().split(b"\n")) == MAX_TERM_BYTES
    check_readable((tmp_path / "data.nt").read_bytes())
    assert [q.triple for q in ox.parse(path=str(tmp_path / "data.nt"), format=ox.RdfFormat.N_TRIPLES)] == triples


@pytest.mark.parametrize("first", ["<http://x.org/" + "a" * 20_000 + ">", "_:" + "b" * 20_000])
def test_n_triples_whose_first_term_outgrows_the_sniffed_head_load_without_a_name(first):
    loaded = load_bytes(f"{first} <http://x.org/p> <http://x.org/o> .\n".encode())
    assert loaded.format == "ntriples" and len(loaded.triples) == 1


# ---- the one pass over the triples


def test_the_one_pass_read_drops_duplicates_fixes_lang_strings_and_indexes_what_the_graph_uses():
    rdf = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
    data = f"""<http://x.org/o> <{rdf}type> <http://www.w3.org/2002/07/owl#Ontology> .
<http://x.org/o> <http://www.w3.org/2002/07/owl#imports> <http://x.org/other> .
<http://x.org/A> <{rdf}type> <http://www.w3.org/2002/07/owl#Class> .
<http://x.org/A> <{rdf}type> <http://www.w3.org/2002/07/owl#Class> .
<http://x.org/A> <http://www.w3.org/2000/01/rdf-schema#label> "a"^^<{rdf}langString> .
<http://x.org/A> <http://x.org/unrelated> "not for the graph" .
""".encode()
    loaded = load_bytes(data, filename="x.nt")
    assert len(loaded.triples) == 5  # the repeated line once
    assert ox.Triple(ox.NamedNode("http://x.org/A"), ox.NamedNode("http://www.w3.org/2000/01/rdf-schema#label"),
                     ox.Literal("a")) in loaded.triples
    assert loaded.ontology_iri == "http://x.org/o" and loaded.imports == ["http://x.org/other"]
    columns = loaded.columns
    assert columns.triples == 5
    rows = {(columns.terms[s], columns.terms[o] if isinstance(columns.terms[o], str) else columns.terms[o].value)
            for s, o in zip(columns.s, columns.o, strict=True)}
    # the triples the graph uses, each once; the unrelated annotation and owl:imports are not among them
    assert rows == {("http://x.org/o", "http://www.w3.org/2002/07/owl#Ontology"),
                    ("http://x.org/A", "http://www.w3.org/2002/07/owl#Class"), ("http://x.org/A", "a")}


def test_the_nesting_check_of_the_one_pass_sees_blank_nodes_linked_by_any_predicate():
    # a chain of blank nodes through a predicate the graph never reads is refused all the same
    lines = [f"_:b{i} <http://x.org/anything> _:b{i + 1} ." for i in range(MAX_NESTING + 1)]
    with pytest.raises(UnsafeInputError) as caught:
        load_bytes("\n".join(lines).encode(), filename="x.nt")
    assert caught.value.fields["reason"] == "nesting"
    lines = [f"_:b{i} <http://x.org/anything> _:b{i + 1} ." for i in range(MAX_NESTING)]
    assert len(load_bytes("\n".join(lines).encode(), filename="x.nt").triples) == MAX_NESTING


def test_the_stored_copy_read_back_in_chunks_gives_the_columns_of_the_upload(tmp_path):
    from mixing_kb.core.ontologies.loading import read_columns_file
    from mixing_kb.core.ontologies.synthetic import generate

    loaded = load_bytes(generate(300, seed=4, annotations=True), filename="x.owl")
    (tmp_path / "data.nt").write_bytes(loaded.ntriples)
    assert [q.triple for q in ox.parse(path=str(tmp_path / "data.nt"), format=ox.RdfFormat.N_TRIPLES)] == \
        loaded.triples
    for chunk_bytes in (97, 4096, 1 << 20):  # lines cut at every kind of place
        columns = read_columns_file(tmp_path / "data.nt", chunk_bytes=chunk_bytes)
        assert (columns.s, columns.p, columns.o) == (loaded.columns.s, loaded.columns.p, loaded.columns.o)
        assert columns.terms == loaded.columns.terms and columns.named == loaded.columns.named
        assert (columns.triples, columns.literal_bytes) == (loaded.columns.triples, loaded.columns.literal_bytes)


# ---- the one pass over the lines, against a plain reading of them

_USED = [f"<{RDF}type>", "<http://www.w3.org/2000/01/rdf-schema#subClassOf>",
         "<http://www.w3.org/2000/01/rdf-schema#label>", "<http://www.w3.org/2002/07/owl#someValuesFrom>",
         f"<{RDF}first>", f"<{RDF}rest>"]
_UNUSED = ["<http://x.org/note>", "<http://www.w3.org/2002/07/owl#imports>"]
OWL = "http://www.w3.org/2002/07/owl#"
_NAMED = [f"<http://x.org/T{i}>" for i in range(6)] + [f"<{OWL}Ontology>"]
_BLANKS = [f"_:b{i}" for i in range(6)]
_LITERALS = ['"x"', '"a b . c"@en', '"1"^^<http://www.w3.org/2001/XMLSchema#integer>', '"x"@de', '""',
             '"say \\"hi\\"\\n"@en-GB', '"\\u00fcber \\\\ tab\\t"', '"ünï"@de-CH', '"x"^^<http://x.org/dt>',
             '"<a> <b> .\\n"']


def _plain_reading(ntriples: bytes):
    """Ids in the order terms first come (subject, then object, line by line), each literal a term of its
    own, for the lines whose predicate the graph reads; links between blank nodes and imports of the others."""
    ids: dict[str, int] = {}
    terms, rows, links, imports = [], [], [], []
    for line in ntriples.decode().splitlines():
        s, p, o = line[:-2].split(" ", 2)
        if p not in _USED:
            if s.startswith("_:") and o.startswith("_:"):
                links.append((s.encode(), o.encode(), len(rows)))
            if p.endswith("#imports>") and o.startswith("<"):
                imports.append(o[1:-1])
            continue
        row = []
        for term in (s, o):
            if term.startswith('"'):
                row.append(len(terms))
                terms.append(next(ox.parse(f"<a:s> <a:p> {term} .".encode(), format=ox.RdfFormat.N_TRIPLES)).object)
                continue
            if term not in ids:
                ids[term] = len(terms)
                terms.append(term[1:-1] if term.startswith("<") else None)
            row.append(ids[term])
        rows.append((row[0], _PREDICATE_IDS[p[1:-1]], row[1]))
    named = {t[1:-1]: i for t, i in ids.items() if t.startswith("<")}
    return terms, named, rows, links, imports


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(_NAMED + _BLANKS), st.sampled_from(_USED + _UNUSED),
                          st.sampled_from(_NAMED + _BLANKS + _LITERALS)), min_size=1, max_size=60))
def test_the_lines_are_numbered_as_a_plain_reading_numbers_them(triples):
    """Duplicates, literals with spaces and dots, blank nodes linked by predicates the graph does not read,
    imports: the columns, the links and the header as reading the lines one by one gives them."""
    data = "".join(f"{s} {p} {o} .\n" for s, p, o in triples).encode()
    loaded = load_bytes(data, filename="x.nt")
    terms, named, rows, links, imports = _plain_reading(loaded.ntriples)
    columns = loaded.columns
    assert columns.terms == terms and columns.named == named
    assert list(zip(columns.s, columns.p, columns.o, strict=True)) == rows
    typed = [terms[s] for s, p, o in rows if p == _PREDICATE_IDS[f"{RDF}type"] and o == named.get(f"{OWL}Ontology")]
    assert loaded.ontology_iri == next((t for t in typed if isinstance(t, str)), None)
    assert [i for i, t in enumerate(terms) if t is None] == columns.blank.nonzero()[0].tolist()
    assert columns.triples == len(loaded.ntriples.splitlines()) == len(set(triples))
    assert loaded.imports == list(dict.fromkeys(imports))
    assert _read(loaded.ntriples).links.others == links


# ---- RDF/XML: invalid IRIs and language tags refused as pyoxigraph's strict parser refuses them

_RDF_XML = ('<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
            'xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#" xmlns:owl="http://www.w3.org/2002/07/owl#" '
            'xmlns:x="{ns}">\n<owl:Class rdf:about="http://x.org/A">\n{body}\n</owl:Class>\n</rdf:RDF>\n')


@pytest.mark.parametrize(("ns", "body", "bad"), [
    ("http://x.org/", '<rdfs:subClassOf rdf:resource="http://x.org/B C"/>', "http://x.org/B C"),  # a row of the graph
    ("http://x.org/", '<rdfs:seeAlso rdf:resource="http://x.org/see also"/>', "see also"),  # a row it does not use
    ("http://x.org/a b#", "<x:note>text</x:note>", "a b"),  # a predicate
    ("http://x.org/", '<rdfs:seeAlso rdf:resource="http://x.org/a> .&#10;&lt;http://x.org/B"/>', "http://x.org/a>"),
    ("http://x.org/", '<rdfs:label xml:lang="en_GB!">A</rdfs:label>', "en_gb!"),  # a language tag
    ("http://x.org/", '<x:size rdf:datatype="http://x.org/my type">1</x:size>', "my type"),  # a datatype
    ("http://x.org/", '<rdfs:subClassOf rdf:resource="http://x.org:port/B"/>', "port"),
    # line breaks that would end a line early, one with what could begin a line of its own after it
    ("http://x.org/", '<rdfs:seeAlso rdf:resource="http://x.org/a> .\n_:b x:p> .\n"/>', "http://x.org/a>"),
    ("http://x.org/", '<rdfs:seeAlso rdf:resource="http://x.org/a> .\n&lt;http://x.org/e> &lt;http://x.org/p> '
                      '&lt;http://x.org/q"/>', "http://x.org/a>"),
])
def test_an_rdf_xml_file_with_an_invalid_iri_or_language_tag_is_refused_as_the_strict_parser_refuses_it(ns, body, bad):
    data = _RDF_XML.format(ns=ns, body=body).encode()
    with pytest.raises(SyntaxError) as strict:
        list(ox.parse(data, format=ox.RdfFormat.RDF_XML, base_iri="http://upload.invalid/"))
    with pytest.raises(OntologyParseError) as refused:
        load_bytes(data, filename="x.owl")
    assert refused.value.fields["format"] == "rdfxml" and bad in refused.value.message
    assert str(strict.value).split(" (line")[0] in refused.value.message  # the strict parser's own words


_SLOTS = {
    "about": '<owl:Class rdf:about="http://x.org/A{}"/>',
    "used": '<owl:Class rdf:about="http://x.org/A"><rdfs:subClassOf rdf:resource="http://x.org/B{}"/></owl:Class>',
    "unused": '<owl:Class rdf:about="http://x.org/A"><rdfs:seeAlso rdf:resource="http://x.org/S{}"/></owl:Class>',
    "language": '<owl:Class rdf:about="http://x.org/A"><rdfs:label xml:lang="en{}">A</rdfs:label></owl:Class>',
    "datatype": '<owl:Class rdf:about="http://x.org/A"><x:size rdf:datatype="http://x.org/t{}">1</x:size></owl:Class>',
    "base": '<owl:Class xml:base="http://x.org/{}" rdf:about="A"/>',
    "namespace": '<owl:Class rdf:about="http://x.org/A"><y:p xmlns:y="http://x.org/{}#">1</y:p></owl:Class>',
}
_TRICKY = " >\n\t{}|\\^`%#?:/._-\"<&aé\u00a0\u2028"


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(_SLOTS)), st.text(alphabet=_TRICKY, max_size=12))
def test_the_lenient_parse_of_rdf_xml_gives_what_the_strict_parse_gives(slot, text):
    """With any characters in an IRI, a language tag or a datatype: the same triples when the strict parse reads
    the file, and its error when it does not."""
    from mixing_kb.core.ontologies.loading import _check_xml, _parse

    value = text.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    body = _SLOTS[slot].format(value)
    data = _RDF_XML.format(ns="http://x.org/", body="").replace("\n\n</owl:Class>", "</owl:Class>" + body).encode()
    _check_xml(data, "rdfxml")  # the checks before any parser: well-formed, whatever the text
    try:
        strict = _parse("rdfxml", data, strict=True)[0].ntriples
    except OntologyParseError as refused:
        with pytest.raises(OntologyParseError) as caught:
            _parse("rdfxml", data)
        assert caught.value.message == refused.message
    else:
        assert _parse("rdfxml", data)[0].ntriples == strict
