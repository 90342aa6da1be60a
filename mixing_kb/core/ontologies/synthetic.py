"""Synthetic OWL ontologies of any size, in RDF/XML, for benchmarks and property tests."""

from __future__ import annotations

import random
from xml.sax.saxutils import escape

__all__ = ["generate"]

BASE = "http://example.org/synthetic#"
_KINDS = ("someValuesFrom", "allValuesFrom")
_WORDS = ("food", "product", "derived", "from", "plant", "animal", "part", "processed", "by", "heating",
          "drying", "grinding", "a", "the", "of", "which", "is", "used", "as", "ingredient", "in", "dishes",
          "source", "organism", "material", "that", "has", "been", "cooked", "raw", "seed", "fruit", "leaf")


def _sentence(rng: random.Random, words: int) -> str:
    text = " ".join(rng.choice(_WORDS) for _ in range(words))
    return text[0].upper() + text[1:] + "."
_CARD = ("minQualifiedCardinality", "maxQualifiedCardinality", "qualifiedCardinality")


def _restriction(rng: random.Random, n: int, props: int, depth: int = 0) -> str:
    roll = rng.random()
    prop = f"p{rng.randrange(props)}"
    if roll < 0.55 or depth > 1:
        kind = rng.choice(_KINDS)
        filler = rng.randrange(n)
        return (f'<owl:Restriction><owl:onProperty rdf:resource="{BASE}{prop}"/>'
                f'<owl:{kind} rdf:resource="{BASE}C{filler}"/></owl:Restriction>')
    if roll < 0.75:
        card = rng.choice(_CARD)
        return (f'<owl:Restriction><owl:onProperty rdf:resource="{BASE}{prop}"/>'
                f'<owl:{card} rdf:datatype="http://www.w3.org/2001/XMLSchema#nonNegativeInteger">'
                f'{rng.randint(0, 4)}</owl:{card}>'
                f'<owl:onClass rdf:resource="{BASE}C{rng.randrange(n)}"/></owl:Restriction>')
    if roll < 0.85:
        return (f'<owl:Restriction><owl:onProperty rdf:resource="{BASE}d{rng.randrange(8)}"/>'
                f'<owl:hasValue rdf:datatype="http://www.w3.org/2001/XMLSchema#decimal">{rng.randint(0, 999) / 10}'
                '</owl:hasValue></owl:Restriction>')
    # A restriction whose filler is itself an expression: nesting.
    inner = _expression(rng, n, props, depth + 1)
    return (f'<owl:Restriction><owl:onProperty rdf:resource="{BASE}{prop}"/>'
            f'<owl:someValuesFrom>{inner}</owl:someValuesFrom></owl:Restriction>')


def _expression(rng: random.Random, n: int, props: int, depth: int = 0) -> str:
    roll = rng.random()
    if roll < 0.45 or depth > 1:
        op = rng.choice(("unionOf", "intersectionOf"))
        members = []
        for _ in range(rng.randint(2, 4)):
            if rng.random() < 0.5:
                members.append(f'<rdf:Description rdf:about="{BASE}C{rng.randrange(n)}"/>')
            else:
                members.append(_restriction(rng, n, props, depth + 1))
        return f'<owl:Class><owl:{op} rdf:parseType="Collection">{"".join(members)}</owl:{op}></owl:Class>'
    if roll < 0.55:
        return f'<owl:Class><owl:complementOf rdf:resource="{BASE}C{rng.randrange(n)}"/></owl:Class>'
    return _restriction(rng, n, props, depth)


def generate(classes: int, *, seed: int = 0, properties: int = 50, expressions_per_class: float = 1.2,
             annotations: bool = False) -> bytes:
    """An RDF/XML ontology with that many classes, a random hierarchy (some cycles, some multiple
    parents), restrictions of every kind, unions, intersections, complements and nested expressions.
    With annotations, each class also carries what OBO ontologies such as FoodOn give theirs: a
    definition, exact synonyms and database cross-references."""
    rng = random.Random(seed)
    out = [
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
        'xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#" xmlns:owl="http://www.w3.org/2002/07/owl#" '
        'xmlns:obo="http://purl.obolibrary.org/obo/" xmlns:oboInOwl="http://www.geneontology.org/formats/oboInOwl#">\n'
        f'<owl:Ontology rdf:about="{BASE[:-1]}"/>\n'
    ]
    for p in range(properties):
        out.append(f'<owl:ObjectProperty rdf:about="{BASE}p{p}">'
                   f'<rdfs:label xml:lang="en">property {p}</rdfs:label></owl:ObjectProperty>\n')
    for d in range(8):
        out.append(f'<owl:DatatypeProperty rdf:about="{BASE}d{d}"/>\n')
    whole = int(expressions_per_class)
    for i in range(classes):
        parts = [f'<owl:Class rdf:about="{BASE}C{i}">',
                 f'<rdfs:label xml:lang="en">{escape(f"class {i}")}</rdfs:label>']
        if i and rng.random() < 0.97:
            parts.append(f'<rdfs:subClassOf rdf:resource="{BASE}C{rng.randrange(max(1, i))}"/>')
            if rng.random() < 0.08:
                parts.append(f'<rdfs:subClassOf rdf:resource="{BASE}C{rng.randrange(classes)}"/>')
        count = whole + (1 if rng.random() < expressions_per_class - whole else 0)
        for _ in range(count):
            parts.append(f"<rdfs:subClassOf>{_expression(rng, classes, properties)}</rdfs:subClassOf>")
        if rng.random() < 0.03:
            parts.append(f"<owl:equivalentClass>{_expression(rng, classes, properties)}</owl:equivalentClass>")
        if rng.random() < 0.2:
            parts.append(f'<rdfs:comment xml:lang="en">{escape(f"Synthetic class number {i}.")}</rdfs:comment>')
        if annotations:
            definition = escape(_sentence(rng, rng.randint(12, 30)))
            parts.append(f'<obo:IAO_0000115 xml:lang="en">{definition}</obo:IAO_0000115>')
            for _ in range(rng.randint(1, 3)):
                synonym = escape(_sentence(rng, rng.randint(2, 4)))
                parts.append(f'<oboInOwl:hasExactSynonym xml:lang="en">{synonym}</oboInOwl:hasExactSynonym>')
            parts.append(f"<oboInOwl:hasDbXref>LANGUAL:C{i:05d}</oboInOwl:hasDbXref>")
        parts.append("</owl:Class>\n")
        out.append("".join(parts))
    out.append("</rdf:RDF>\n")
    return "".join(out).encode()
