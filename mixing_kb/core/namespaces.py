"""The namespace IRIs the code names, as plain strings, and local_name(iri).

    >>> OWL + "Class"
    'http://www.w3.org/2002/07/owl#Class'
    >>> local_name(MIX + "Whisk")
    'Whisk'
"""

from __future__ import annotations

from functools import lru_cache

__all__ = [
    "RDF", "RDFS", "OWL", "XSD", "SKOS", "DC", "DCTERMS", "SWRL",
    "MIX", "DUL", "SOMA", "OBOINOWL", "local_name",
]

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
OWL = "http://www.w3.org/2002/07/owl#"
XSD = "http://www.w3.org/2001/XMLSchema#"
SKOS = "http://www.w3.org/2004/02/skos/core#"
DC = "http://purl.org/dc/elements/1.1/"
DCTERMS = "http://purl.org/dc/terms/"
SWRL = "http://www.w3.org/2003/11/swrl#"

MIX = "http://www.ease-crc.org/ont/mixing#"
DUL = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#"
SOMA = "http://www.ease-crc.org/ont/SOMA.owl#"
OBOINOWL = "http://www.geneontology.org/formats/oboInOwl#"


@lru_cache(maxsize=1 << 16)  # the graph builder asks for the same IRIs many times over
def local_name(iri: str) -> str:
    """The last non-empty part of an IRI after '#', '/' or ':'; the IRI itself if it has none."""
    iri = str(iri)
    trimmed = iri.rstrip("#/:")
    for sep in ("#", "/", ":"):  # a fragment first, even if it holds a '/'
        if sep in trimmed:
            return trimmed.rsplit(sep, 1)[-1]
    return trimmed or iri
