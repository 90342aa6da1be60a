"""Class expressions and data ranges written in Manchester syntax, from RDF triples with blank nodes."""

from __future__ import annotations

import pyoxigraph as ox
import pytest

from mixing_kb.core.namespaces import OWL, RDF, XSD
from mixing_kb.core.ontologies.manchester import Literal, Manchester, literal, manchester

EX = "http://example.org/m#"
A, B, C = EX + "A", EX + "B", EX + "C"
P, Q, D = EX + "p", EX + "q", EX + "d"
FIRST, REST, NIL = RDF + "first", RDF + "rest", RDF + "nil"


class Graph:
    """Blank nodes made by hand: each call returns a new key with its description."""

    def __init__(self) -> None:
        self.blanks: dict[str, dict[str, list]] = {}

    def node(self, **props) -> str:
        key = f"_:b{len(self.blanks)}"
        self.blanks[key] = {(OWL + k if ":" not in k else k): [v] for k, v in props.items()}
        return key

    def list(self, *items) -> str:
        head = NIL
        for item in reversed(items):
            key = f"_:b{len(self.blanks)}"
            self.blanks[key] = {FIRST: [item], REST: [head]}
            head = key
        return head

    def some(self, prop, filler):
        return self.node(onProperty=prop, someValuesFrom=filler)

    def only(self, prop, filler):
        return self.node(onProperty=prop, allValuesFrom=filler)

    def and_(self, *items):
        return self.node(intersectionOf=self.list(*items))

    def or_(self, *items):
        return self.node(unionOf=self.list(*items))

    def write(self, term) -> str:
        return manchester(term, self.blanks)


@pytest.fixture
def g() -> Graph:
    return Graph()


def test_named_classes_and_builtins(g):
    assert g.write(A) == "A"
    assert g.write(OWL + "Thing") == "owl:Thing"
    assert g.write(XSD + "integer") == "xsd:integer"


def test_quantifiers(g):
    assert g.write(g.some(P, A)) == "p some A"
    assert g.write(g.only(P, A)) == "p only A"


def test_nested_restriction_filler_is_parenthesised(g):
    assert g.write(g.some(P, g.only(Q, A))) == "p some (q only A)"
    assert g.write(g.only(P, g.some(Q, g.some(P, B)))) == "p only (q some (p some B))"


def test_value_self_and_literals(g):
    assert g.write(g.node(onProperty=D, hasValue=Literal("0.14", XSD + "decimal"))) == "d value 0.14"
    assert g.write(g.node(onProperty=D, hasValue=Literal("3", XSD + "integer"))) == "d value 3"
    assert g.write(g.node(onProperty=D, hasValue=Literal("x"))) == 'd value "x"'
    assert g.write(g.node(onProperty=D, hasValue=Literal("Suppe", None, "de"))) == 'd value "Suppe"@de'
    assert g.write(g.node(onProperty=D, hasValue=Literal("1", XSD + "int"))) == 'd value "1"^^xsd:int'
    assert g.write(g.node(onProperty=P, hasValue=EX + "bob")) == "p value bob"
    assert g.write(g.node(onProperty=P, hasSelf=Literal("true", XSD + "boolean"))) == "p Self"


def test_literal_forms():
    assert literal(Literal("abc")) == '"abc"'
    assert literal(Literal('say "hi"')) == '"say \\"hi\\""'
    assert literal(Literal("12", XSD + "integer")) == "12"
    assert literal(Literal("twelve", XSD + "integer")) == '"twelve"^^xsd:integer'
    assert literal(Literal("1.5", XSD + "double")) == '"1.5"^^xsd:double'
    assert literal(Literal("true", XSD + "boolean")) == '"true"^^xsd:boolean'
    # pyoxigraph's literals are read the same way
    assert literal(ox.Literal("0.14", datatype=ox.NamedNode(XSD + "decimal"))) == "0.14"
    assert literal(ox.Literal("soup", language="en")) == '"soup"@en'
    assert literal(ox.Literal("soup")) == '"soup"'


def test_cardinalities_plain_and_qualified(g):
    n = Literal("2", XSD + "nonNegativeInteger")
    assert g.write(g.node(onProperty=P, minCardinality=n)) == "p min 2"
    assert g.write(g.node(onProperty=P, maxCardinality=n)) == "p max 2"
    assert g.write(g.node(onProperty=P, cardinality=n)) == "p exactly 2"
    assert g.write(g.node(onProperty=P, minQualifiedCardinality=n, onClass=A)) == "p min 2 A"
    assert g.write(g.node(onProperty=P, maxQualifiedCardinality=n, onClass=g.or_(A, B))) == "p max 2 (A or B)"
    assert g.write(g.node(onProperty=P, qualifiedCardinality=Literal("1", XSD + "nonNegativeInteger"),
                          onClass=A)) == "p exactly 1 A"
    assert g.write(g.node(onProperty=D, qualifiedCardinality=Literal("1", XSD + "nonNegativeInteger"),
                          onDataRange=XSD + "string")) == "d exactly 1 xsd:string"


def test_boolean_operators_and_precedence(g):
    assert g.write(g.and_(A, B, C)) == "A and B and C"
    assert g.write(g.or_(A, g.and_(B, C))) == "A or (B and C)"
    assert g.write(g.and_(A, g.or_(B, C))) == "A and (B or C)"
    assert g.write(g.node(complementOf=A)) == "not A"
    assert g.write(g.node(complementOf=g.and_(A, B))) == "not (A and B)"
    assert g.write(g.and_(A, g.node(complementOf=B))) == "A and not B"
    assert g.write(g.and_(A, g.some(P, B))) == "A and (p some B)"
    assert g.write(g.some(P, g.node(complementOf=A))) == "p some not A"


def test_the_mixing_shape(g):
    one = Literal("1", XSD + "nonNegativeInteger")
    follow = g.node(onProperty=EX + "followedBy", qualifiedCardinality=one, onClass=EX + "Motion")
    expr = g.some(EX + "hasMotion", g.and_(EX + "WhirlstormMotion", follow))
    assert g.write(expr) == "hasMotion some (WhirlstormMotion and (followedBy exactly 1 Motion))"


def test_one_of_individuals_and_literals(g):
    assert g.write(g.node(oneOf=g.list(EX + "red", EX + "green"))) == "{red, green}"
    assert g.write(g.some(P, g.node(oneOf=g.list(EX + "red")))) == "p some {red}"
    literals = g.node(oneOf=g.list(Literal("1", XSD + "integer"), Literal("a")))
    assert g.write(g.some(D, literals)) == 'd some {1, "a"}'


def test_inverse_properties(g):
    inv = g.node(inverseOf=P)
    assert g.write(g.some(inv, A)) == "inverse p some A"
    assert g.write(g.some(g.node(inverseOf=g.node(inverseOf=P)), A)) == "inverse inverse p some A"


def test_data_ranges_and_facets(g):
    facets = g.list(g.node(**{XSD + "minInclusive": Literal("5", XSD + "integer")}),
                    g.node(**{XSD + "maxExclusive": Literal("10", XSD + "integer")}))
    restricted = g.node(onDatatype=XSD + "integer", withRestrictions=facets)
    assert g.write(g.some(D, restricted)) == "d some xsd:integer[>= 5, < 10]"
    pattern = g.node(onDatatype=XSD + "string",
                     withRestrictions=g.list(g.node(**{XSD + "pattern": Literal("[a-z]+")})))
    assert g.write(g.only(D, pattern)) == 'd only xsd:string[pattern "[a-z]+"]'
    assert g.write(g.some(D, g.node(datatypeComplementOf=XSD + "integer"))) == "d some not xsd:integer"
    union = g.node(unionOf=g.list(XSD + "integer", XSD + "string"))
    assert g.write(g.some(D, union)) == "d some (xsd:integer or xsd:string)"


def test_deep_nesting(g):
    expr = A
    for _ in range(5):
        expr = g.some(P, g.and_(B, expr))
    assert g.write(expr) == ("p some (B and (p some (B and (p some (B and (p some (B and "
                             "(p some (B and A)))))))))")


def test_labels_and_quoting():
    blanks = {"_:r": {OWL + "onProperty": [P], OWL + "someValuesFrom": [A]}}
    names = {P: "has part", A: "sweet potato"}
    assert manchester("_:r", blanks, lambda iri, role: names[iri]) == "'has part' some 'sweet potato'"
    assert manchester(A, blanks, lambda iri, role: "some") == "'some'"
    assert manchester(A, blanks, lambda iri, role: "O'Brien pie") == "'O\\'Brien pie'"


def test_describe_may_be_a_function(g):
    r = g.some(P, A)
    assert Manchester(lambda key: g.blanks.get(key))(r) == "p some A"


def test_cycles_and_malformed_input_end(g):
    loop = "_:loop"
    g.blanks[loop] = {OWL + "onProperty": [P], OWL + "someValuesFrom": [loop]}
    assert g.write(loop) == "p some …"
    cell = "_:cell"  # a list whose rest is itself
    g.blanks[cell] = {FIRST: [A], REST: [cell]}
    assert g.write(g.node(unionOf=cell)) == "A"
    cell2 = "_:cell2"  # a list with a cell that has no rdf:first
    g.blanks[cell2] = {REST: [g.list(A, B)]}
    assert g.write(g.node(intersectionOf=cell2)) == "A and B"
    assert g.write(g.node(intersectionOf=NIL)) == "owl:Thing"
    assert g.write("_:unknown") == "?"
    assert g.write(g.node(onProperty=P)) == "p ?"
    deep = A
    for _ in range(200):
        deep = g.some(P, deep)
    assert g.write(deep).endswith("…" + ")" * 64)
