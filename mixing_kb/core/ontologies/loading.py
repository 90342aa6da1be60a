"""Reading an ontology file in any of nine syntaxes, safely, into one list of RDF triples.

    >>> loaded = load_bytes(b"@prefix owl: <http://www.w3.org/2002/07/owl#> . <http://x.org/A> a owl:Class .")
    >>> loaded.format, len(loaded.triples)
    ('turtle', 1)

The syntax is recognised by content first and by file name second; when the first guess does not
parse, the other syntaxes of its family are tried. Nothing is ever fetched: not owl:imports, not
DTDs, not external entities, not remote JSON-LD contexts. XML inputs are refused before parsing when
their DOCTYPE asks for anything but small internal entities, which are expanded here, bounded.

Every check before the parsers runs in time linear in the file, and shapes the parsers themselves
read in more than linear time are refused before they run. The limits, none of which a real ontology
comes near:

- MAX_NESTING (64) levels of brackets, class expressions or blank nodes; MAX_XML_DEPTH (256) XML
  levels for RDF/XML (422 unsafe_input, reason "nesting");
- MAX_XML_ATTRIBUTES (1000) attributes on one RDF/XML element, namespace declarations included,
  and MAX_XML_NAMESPACES (1000) declarations in scope at once (reasons "attributes" and
  "namespaces"): pyoxigraph's time grows with their square, or with their number on every element;
- MAX_XML_LITERAL_BYTES (16 MiB) of namespace declarations copied into XML literals (reason
  "xml_literal");
- entities: MAX_ENTITY_BYTES (64 KB) each, MAX_ENTITIES_BYTES (1 MB) in all, MAX_ENTITY_NESTING (16)
  levels (reason "entity_expansion");
- MAX_TOKEN_BYTES (16 MiB, pyoxigraph's buffer) of one token in the text syntaxes and
  MAX_XML_TOKEN_BYTES (10 MB, libxml2's) of one XML name or attribute value, and a parser out of
  memory (413 too_large, reasons "token_too_long" and "memory");
- MAX_TERM_BYTES (8 MiB) of one line of the stored N-Triples copy, checked by check_readable on the
  N-Triples before they are written (413 too_large, reason "term_too_long"): pyoxigraph reads back at
  most 16 MiB of one term, so a longer one would store an upload that no query could read.

The triples come out as N-Triples written by pyoxigraph (Loaded.ntriples, the stored copy as it is),
and the one pass over them reads those lines rather than a Python object per term.
"""

from __future__ import annotations

import gc
import os
import re
import xml.parsers.expat
from array import array
from collections.abc import Iterable
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from itertools import islice
from pathlib import PurePosixPath
from typing import Literal

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyhornedowl
import pyoxigraph as ox
from lxml import etree

from ..errors import OntologyParseError, UnsafeInputError, UnsupportedFormatError, UploadTooLargeError
from ..models import FORMATS
from ..namespaces import OWL, RDF
from .graph import _RELEVANT

__all__ = ["Loaded", "Columns", "load_bytes", "read_columns", "FORMATS", "detect_format", "check_readable"]

# Deeper nesting makes py-horned-owl overflow its stack (a crash, not an error) and pyoxigraph's
# RDF/XML and JSON-LD parsers slow down with the square of the depth; real ontologies stay far below.
MAX_NESTING = 64
MAX_XML_DEPTH = 256  # libxml2's own limit without XML_PARSE_HUGE; RDF/XML is held to it
MAX_ENTITY_BYTES = 64 * 1024
MAX_ENTITIES_BYTES = 1024 * 1024
MAX_ENTITY_NESTING = 16
# pyoxigraph's RDF/XML parser takes time quadratic in the attributes of one element and linear in
# the namespaces in scope on every element; real files declare a few dozen, on the root.
MAX_XML_ATTRIBUTES = 1000
MAX_XML_NAMESPACES = 1000
# An XML literal (rdf:parseType="Literal") gets every namespace in scope copied onto each of its
# top elements: a small file can ask for gigabytes.
MAX_XML_LITERAL_BYTES = 16 * 1024 * 1024
# pyoxigraph's N-Triples reader, which reads every stored copy back (the store, the SPARQL
# workers), holds at most 16 MiB of one term (2**24 bytes less a few, found by trying); every
# line of the stored copy is held to half that, so each of its terms reads back.
MAX_TERM_BYTES = 8 * 1024 * 1024
MAX_TOKEN_BYTES = 16 * 1024 * 1024  # pyoxigraph's own buffer: a longer token in Turtle, JSON-LD, ... is refused
MAX_XML_TOKEN_BYTES = 10_000_000  # libxml2's limit on one name or attribute value, without XML_PARSE_HUGE

# Relative IRIs resolve against this, as other tools resolve them against the file's location;
# the .invalid domain (RFC 2606) can never be fetched.
BASE_IRI = "http://upload.invalid/"

_RDF_FORMATS = {
    "rdfxml": ox.RdfFormat.RDF_XML,
    "turtle": ox.RdfFormat.TURTLE,
    "ntriples": ox.RdfFormat.N_TRIPLES,
    "n3": ox.RdfFormat.N3,
    "jsonld": ox.RdfFormat.JSON_LD,
    "trig": ox.RdfFormat.TRIG,
}
_NAMED_GRAPHS = {"trig", "jsonld"}
_HORNED: dict[str, Literal["owx", "ofn", "omn", "obo"]] = {"owlxml": "owx", "ofn": "ofn", "omn": "omn", "obo": "obo"}
_FAMILY = {
    "rdfxml": ("rdfxml", "owlxml"),
    "owlxml": ("owlxml", "rdfxml"),
    "turtle": ("turtle", "trig", "n3"),
    "ntriples": ("ntriples", "turtle", "trig", "n3"),
    "trig": ("trig", "turtle", "n3"),
    "n3": ("n3", "turtle", "trig"),
    "jsonld": ("jsonld",),
    "ofn": ("ofn", "omn"),
    "omn": ("omn", "ofn"),
    "obo": ("obo",),
}
_EXTENSIONS = {
    ".owl": ("rdfxml", "owlxml", "ofn"),
    ".rdf": ("rdfxml",),
    ".xml": ("rdfxml", "owlxml"),
    ".ttl": ("turtle",),
    ".nt": ("ntriples",),
    ".n3": ("n3",),
    ".jsonld": ("jsonld",),
    ".json": ("jsonld",),
    ".trig": ("trig",),
    ".owx": ("owlxml",),
    ".ofn": ("ofn",),
    ".omn": ("omn",),
    ".obo": ("obo",),
}


_HEAD = 16 * 1024
_BOM = b"\xef\xbb\xbf"
_MAGIC = {
    b"\x1f\x8b": "gzip-compressed",
    b"PK\x03\x04": "a ZIP archive",
    b"BZh": "bzip2-compressed",
    b"\xfd7zXZ\x00": "xz-compressed",
    b"%PDF": "a PDF document",
}


@dataclass
class Columns:
    """The triples the graph uses, as integer columns in the file's order, made in the same pass as the read."""

    terms: list  # id -> IRI (str), Literal, or None for a blank node
    named: dict[str, int]
    s: array
    p: array
    o: array
    triples: int  # all the triples read, those the graph does not use too
    literal_bytes: int  # the N-Triples bytes of the literals, for the memory estimate
    blank: np.ndarray  # a flag per term, set for the blank nodes


@dataclass(frozen=True)
class Loaded:
    """An ontology file read into RDF triples, with what it says about itself."""

    format: str
    ntriples: bytes = field(repr=False)  # its triples as N-Triples, without duplicates, in the file's order
    ontology_iri: str | None = None
    imports: list[str] = field(default_factory=list)
    prefixes: dict[str, str] = field(default_factory=dict)
    columns: Columns | None = field(default=None, repr=False, compare=False)

    @cached_property
    def triples(self) -> list[ox.Triple]:
        """Its triples as pyoxigraph objects, read from ntriples when first asked."""
        return [t.triple for t in ox.parse(self.ntriples, format=ox.RdfFormat.N_TRIPLES)]


def detect_format(data: bytes, *, filename: str | None = None) -> str:
    """The syntax the file is most likely in, by content first and file name second."""
    _refuse_non_text(data)
    return _candidates(data, filename)[0]


def load_bytes(data: bytes, *, filename: str | None = None) -> Loaded:
    """Parse an ontology file in any syntax of FORMATS, refusing unsafe input, fetching nothing."""
    with paused_gc():
        return _load_bytes(data, filename)


@contextmanager
def paused_gc():
    """The cyclic garbage collector off for a while: reading makes millions of small objects and no
    cycles, which it would scan again and again (a third of the time of a big file). What was made
    meanwhile and lives on (terms, indexes, graphs) then joins the oldest generation at once."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            # freeze then unfreeze: every tracked object into the oldest generation in two list splices, rather
            # than through the young collections, each of which would scan all of it (and a graph's is large)
            gc.freeze()
            gc.unfreeze()
            gc.enable()


def _load_bytes(data: bytes, filename: str | None) -> Loaded:
    if data.startswith(_BOM):
        data = data[len(_BOM):]
    _refuse_non_text(data)
    _check_utf8(data)
    candidates = _candidates(data, filename)
    if candidates[0] in ("rdfxml", "owlxml"):
        try:
            data = _prepare_xml(data)
        except (UnsafeInputError, OntologyParseError) as exc:
            exc.fields["format"] = candidates[0]
            raise
        try:
            _check_xml(data, candidates[0])
        except MemoryError as exc:
            raise _out_of_memory(candidates[0], exc) from None
    errors: list[OntologyParseError] = []
    for fmt in candidates:
        # Only a file that names rdf:langString can hold one without a language; most never do.
        lang_strings = fmt in _HORNED or b"langString" in data
        try:
            read, prefixes = _parse(fmt, data, lang_strings)
        except OntologyParseError as exc:
            errors.append(exc)
            continue
        except MemoryError as exc:
            raise _out_of_memory(fmt, exc) from None
        if not read.ntriples:
            raise OntologyParseError(
                f"The file parses as {FORMATS[fmt]} but holds nothing: not one triple or axiom.", format=fmt
            )
        depth = _nesting_depth(read.links)
        if depth > MAX_NESTING:
            # flat syntaxes (N-Triples, Turtle's _:b labels) nest without brackets; the graph recurses
            raise UnsafeInputError(
                f"The {FORMATS[fmt]} file nests class expressions or other blank nodes {depth} levels deep, more "
                f"than {MAX_NESTING}; such nesting is refused, as reading the expressions would recurse that deep.",
                format=fmt, reason="nesting", limit_depth=MAX_NESTING,
            )
        return Loaded(fmt, read.ntriples, read.ontology_iri, list(dict.fromkeys(read.imports)), prefixes, read.columns)
    first = errors[0]
    message = first.message
    if len(candidates) > 1:
        message += " It does not parse as " + " or ".join(FORMATS[f] for f in candidates[1:]) + " either."
    raise OntologyParseError(message, **{**first.fields, "tried": list(candidates)})


def check_readable(ntriples: bytes) -> None:
    """Refuse N-Triples (the stored copy of an upload) holding a line longer than MAX_TERM_BYTES."""
    if len(ntriples) <= MAX_TERM_BYTES:
        return
    lines = ntriples.split(b"\n")
    longest = max(lines, key=len)
    if len(longest) > MAX_TERM_BYTES:
        raise _term_too_long(longest)


def _term_too_long(line: bytes) -> UploadTooLargeError:
    """The refusal of a triple whose N-Triples line is too long to read back, naming its longest term."""
    subject, predicate, obj = line.split(b" ", 2)
    obj = obj[:-2]  # " ."
    # as N-Triples writes them: IRIs in <>, blank nodes as _:id, a literal's escaped text in quotes
    sizes = {"subject": len(subject), "predicate": len(predicate),
             "object": obj.rindex(b'"') + 1 if obj.startswith(b'"') else len(obj)}
    role = max(sizes, key=sizes.__getitem__)
    term = {"subject": subject, "predicate": predicate, "object": obj}[role]
    kind = {b'"'[0]: "a literal", b"<"[0]: "an IRI"}.get(term[0], "a blank node")
    about = subject[1:-1].decode("utf-8", "replace") if subject.startswith(b"<") and role != "subject" else ""
    where = f" about <{about[:80]}{'…' if len(about) > 80 else ''}>" if about else ""
    return UploadTooLargeError(
        f"The {role} of a triple{where} is {kind} of {sizes[role]:,} bytes as N-Triples, in a line of "
        f"{len(line):,} bytes; every line of the stored copy is held to {MAX_TERM_BYTES // (1024 * 1024)} MiB, so "
        "that it reads back.",
        reason="term_too_long", term=role, term_bytes=sizes[role], line_bytes=len(line), limit_bytes=MAX_TERM_BYTES,
    )


# ---- recognising the syntax


def _refuse_non_text(data: bytes) -> None:
    """Refuse empty, binary, compressed and UTF-16 input before anything looks further."""
    if not data.strip():
        raise OntologyParseError("The file is empty; there is no ontology in it.", format=None)
    head = data[:_HEAD]
    for magic, what in _MAGIC.items():
        if head.startswith(magic):
            raise UnsupportedFormatError(
                f"The file is {what}, not an ontology; unpack it and upload the ontology file.")
    half, odd, even = len(head) // 2, head[1::2].count(0), head[0::2].count(0)
    ascii_in_utf16 = half > 4 and (odd > 0.4 * half > 8 * even or even > 0.4 * half > 8 * odd)
    if head.startswith((b"\xff\xfe", b"\xfe\xff")) or ascii_in_utf16:
        raise UnsupportedFormatError("The file is UTF-16 text; save it as UTF-8 and upload it again.")
    if b"\x00" in head:
        raise UnsupportedFormatError("The file is binary, not an ontology in a text syntax.")


def _check_utf8(data: bytes) -> None:
    """Refuse text that is not UTF-8, saying where."""
    if data.isascii():
        return
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise UnsupportedFormatError(
            f"The file is not UTF-8 text: byte 0x{data[exc.start]:02X} on line {line} is not UTF-8; "
            "save the file as UTF-8 and upload it again.",
            line=line,
        ) from None


def _candidates(data: bytes, filename: str | None) -> list[str]:
    """The syntaxes to try, best guess first."""
    by_name = _EXTENSIONS.get(PurePosixPath((filename or "").replace("\\", "/")).suffix.lower(), ())
    guess = _sniff(data)
    if guess:
        family = list(_FAMILY[guess])
        preferred = [f for f in by_name if f in family and f != "ntriples"]
        if preferred:
            family.remove(preferred[0])
            family.insert(0, preferred[0])
        return family
    if by_name:
        return list(dict.fromkeys(f for fmt in by_name for f in _FAMILY[fmt]))
    raise UnsupportedFormatError(
        "The file is in none of the syntaxes this tool reads ("
        + ", ".join(FORMATS.values())
        + "), and its name gives no hint.",
        formats=list(FORMATS),
    )


_COMMENT_LINES = re.compile(rb"(?:[ \t\r\n]+|#[^\n]*\n?)*")
_XML_START = re.compile(r"<(?:\?xml|!--|!DOCTYPE|[A-Za-z_][\w.-]*(?::[A-Za-z_][\w.-]*)?(?:\s|/?>))", re.I)
_OFN = re.compile(r"^[ \t]*(?:Prefix|Ontology)\s*\(", re.M)
_OMN = re.compile(
    r"^[ \t]*(?:Prefix|Ontology|Class|ObjectProperty|DataProperty|AnnotationProperty|Individual|Datatype)"
    r":(?:\s|$)", re.M
)
# OBO's header tags are lower case ("format-version: 1.2"), Manchester's keywords capitalised.
_OBO = re.compile(
    r"^(?:format-version|data-version|ontology|default-namespace|subsetdef|synonymtypedef|idspace):[ \t]|^\[Term\]\s*$",
    re.M,
)
_TURTLE = re.compile(r"^[ \t]*(?:@prefix|@base)\b|^[ \t]*(?:PREFIX|BASE)\s", re.M | re.I)
_N3 = re.compile(r"=>|<=|@forAll|@forSome|@keywords")
_TRIG = re.compile(r"^[ \t]*(?:GRAPH\s+)?(?:<[^>\s]*>|[\w.-]*:[\w.-]*|_:\S+)?\s*\{", re.M | re.I)
_NTRIPLES = re.compile(r'(?:<[^>\s]*>|_:\S+)[ \t]+<[^>\s]*>[ \t]+(?:<[^>\s]*>|_:\S+|")')
_ONE_LONG_TERM = re.compile(r"(?:<[^>\s]*+|_:\S*+)\Z")  # the head ends inside the first IRI or label
_LITERALS_IRIS_COMMENTS = re.compile(r'"(?:[^"\\\n]|\\.)*"|<[^<>\s]*>|#[^\n]*')
_TURTLE_START = re.compile(r"(?:<[^>\s]*>|_:\S+|[A-Za-z][\w.-]*:\S|\[|\()")


def _sniff(data: bytes) -> str | None:
    """The syntax the first kilobytes of the file look like, or None."""
    if data.startswith(_BOM):
        data = data[len(_BOM):]
    skipped = _COMMENT_LINES.match(data, 0, 256 * 1024)  # matches always, if only the empty string
    start = skipped.end() if skipped else 0
    text = data[start:start + _HEAD].decode("utf-8", "replace")
    if _NTRIPLES.match(text) or _ONE_LONG_TERM.match(text):
        return "ntriples"  # or the rest of its family, tried after it
    if _XML_START.match(text):
        return _sniff_xml(data[:start + _HEAD].decode("utf-8", "replace"))
    if text.startswith("{"):
        return "jsonld" if re.match(r"\{\s*(?:\"|\}|$)", text) else "trig"
    if text.startswith("[") and re.match(r"\[\s*(?:\{|\"|\]|$)", text):
        return "jsonld"
    if _OBO.match(text) or (_OBO.search(text) and "[Term]" in text):
        return "obo"
    if _OFN.search(text):
        return "ofn"
    if _OMN.search(text):
        return "omn"
    if _TURTLE.search(text) or _TURTLE_START.match(text):
        code = _LITERALS_IRIS_COMMENTS.sub("", text)
        if _N3.search(code):
            return "n3"
        return "trig" if _TRIG.search(code) else "turtle"
    return None


_DOCTYPE = re.compile(r"<!DOCTYPE(?:[^\[>]++|\[[^\]]*+\])*+>")


def _without(text: str, opener: str, closer: str) -> str:
    """The text without its spans from opener to closer (or to the end), in one pass.

    A lazy regex such as '<!--.*?-->' rescans the rest of the text from every opener that is never
    closed: quadratic in a head full of '<!--'.
    """
    pieces, pos = [], 0
    while (start := text.find(opener, pos)) >= 0:
        pieces.append(text[pos:start])
        end = text.find(closer, start + len(opener))
        pos = len(text) if end < 0 else end + len(closer)
    pieces.append(text[pos:])
    return "".join(pieces)


def _sniff_xml(head: str) -> str:
    """RDF/XML or OWL/XML, from the root element; other XML is refused."""
    head = _without(head, "<!--", "-->")
    start = head.find("<!DOCTYPE")
    doctype_end = _DOCTYPE.match(head, start) if start >= 0 else None
    body = head[:start] + head[doctype_end.end():] if doctype_end else head
    root = re.search(r"<([A-Za-z_][\w.:-]*)([^>]*)", _without(body, "<?", "?>"))
    doctype = re.search(r"<!DOCTYPE\s+([^\s\[>]+)", head)
    name = root.group(1) if root else (doctype.group(1) if doctype else "")
    attributes = root.group(2) if root else ""
    if name.lower() == "html" or (doctype and doctype.group(1).lower() == "html"):
        raise UnsupportedFormatError("The file is an HTML page, not an ontology; upload the ontology file itself.")
    if name.split(":")[-1] == "Ontology" and "rdf:about" not in attributes:
        return "owlxml"
    if RDF in head or name.endswith(":RDF") or name == "RDF":
        return "rdfxml"
    if OWL in head:
        return "owlxml"
    raise UnsupportedFormatError(
        f"The file is XML with the root element <{name}>, neither RDF/XML nor OWL/XML.", format="xml"
    )


# ---- XML: the DOCTYPE, entities, well-formedness, depth


_WS = b" \t\r\n"
_XML_NAME = rb"[A-Za-z_:\x80-\xff][-A-Za-z0-9._:\x80-\xff]*"
_CHAR_REF = re.compile(rb"&#(?:x([0-9A-Fa-f]+)|([0-9]+));")
_ENTITY_REF = re.compile(rb"&(" + _XML_NAME + rb");")
_PREDEFINED = {b"amp", b"lt", b"gt", b"quot", b"apos"}


def _line(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _prepare_xml(data: bytes) -> bytes:
    """The document with its DOCTYPE checked, removed and its internal entities expanded in place."""
    found = _find_doctype(data)
    if found is None:
        return data
    start, end, entities = found
    blank = b"\n" * data.count(b"\n", start, end)
    if not entities:
        return data[:start] + blank + data[end:]
    expanded = _expand_entities(entities, data)
    body = _substitute(data, end, expanded)
    return data[:start] + blank + body


def _skip_ws(data: bytes, pos: int) -> int:
    while pos < len(data) and data[pos] in _WS:
        pos += 1
    return pos


def _find_doctype(data: bytes) -> tuple[int, int, dict[bytes, tuple[bytes, int]]] | None:
    """Where the DOCTYPE starts and ends, and its internal entities, refusing anything external."""
    pos = len(_BOM) if data.startswith(_BOM) else 0
    while True:
        pos = _skip_ws(data, pos)
        if data.startswith(b"<?", pos):
            pos = _after(data, b"?>", pos, "processing instruction")
        elif data.startswith(b"<!--", pos):
            pos = _after(data, b"-->", pos, "comment")
        elif data.startswith(b"<!DOCTYPE", pos):
            break
        else:
            return None
    start = pos
    pos = _skip_ws(data, pos + len(b"<!DOCTYPE"))
    name = re.compile(_XML_NAME).match(data, pos)
    if not name:
        raise _xml_error("The DOCTYPE has no root element name", data, pos)
    pos = _skip_ws(data, name.end())
    external = re.compile(rb"(SYSTEM|PUBLIC)\b").match(data, pos)
    if external:
        literal = re.compile(rb"""(?:\s+("[^"]*"|'[^']*'))+""").match(data, external.end())
        where = literal.group(0).split()[-1].decode("utf-8", "replace") if literal else "somewhere"
        raise UnsafeInputError(
            f"The file asks for an external DTD ({where}); external DTDs are never fetched, so remove "
            "the SYSTEM or PUBLIC part of its DOCTYPE.",
            format="xml", reason="external_dtd", line=_line(data, pos),
        )
    entities: dict[bytes, tuple[bytes, int]] = {}
    if data.startswith(b"[", pos):
        pos = _internal_subset(data, pos + 1, entities)
        pos = _skip_ws(data, pos)
    if not data.startswith(b">", pos):
        raise _xml_error("The DOCTYPE is not closed with '>'", data, pos)
    return start, pos + 1, entities


def _after(data: bytes, marker: bytes, pos: int, what: str) -> int:
    end = data.find(marker, pos)
    if end < 0:
        raise _xml_error(f"A {what} is never closed", data, pos)
    return end + len(marker)


def _xml_error(what: str, data: bytes, pos: int) -> OntologyParseError:
    line = _line(data, pos)
    return OntologyParseError(f"{what} (line {line}).", format="xml", line=line)


def _internal_subset(data: bytes, pos: int, entities: dict[bytes, tuple[bytes, int]]) -> int:
    """Read the declarations between '[' and ']', keeping internal general entities; refuse the rest."""
    decl = re.compile(rb"""<!(ENTITY|ELEMENT|ATTLIST|NOTATION)\b((?:[^>"']|"[^"]*"|'[^']*')*)>""")
    entity = re.compile(rb"\s+(" + _XML_NAME + rb""")\s+(?:("[^"]*"|'[^']*')|(SYSTEM|PUBLIC)\b(.*))\s*$""", re.S)
    while True:
        pos = _skip_ws(data, pos)
        if pos >= len(data):
            raise _xml_error("The DOCTYPE's internal subset is never closed with ']'", data, pos)
        if data.startswith(b"]", pos):
            return pos + 1
        if data.startswith(b"%", pos):
            raise _parameter_entity(data, pos)
        if data.startswith(b"<!--", pos):
            pos = _after(data, b"-->", pos, "comment")
            continue
        if data.startswith(b"<?", pos):
            pos = _after(data, b"?>", pos, "processing instruction")
            continue
        m = decl.match(data, pos)
        if not m:
            raise _xml_error("The DOCTYPE holds something that is not a declaration", data, pos)
        if m.group(1) == b"ENTITY":
            if re.match(rb"\s+%", m.group(2)):
                raise _parameter_entity(data, pos)
            e = entity.match(m.group(2))
            if not e:
                raise _xml_error("An ENTITY declaration does not parse", data, pos)
            name = e.group(1)
            if e.group(3):
                where = (e.group(4).split() or [b"?"])[-1].decode("utf-8", "replace")
                raise UnsafeInputError(
                    f"The file declares the external entity '{name.decode('utf-8', 'replace')}' ({where}); "
                    "external entities are never read, from disk or network.",
                    format="xml", reason="external_entity", entity=name.decode("utf-8", "replace"),
                    line=_line(data, pos),
                )
            value = e.group(2)[1:-1]
            if b"%" in value and re.search(rb"%" + _XML_NAME + rb";", value):
                raise _parameter_entity(data, pos)
            entities.setdefault(name, (value, pos))
        pos = m.end()


def _parameter_entity(data: bytes, pos: int) -> UnsafeInputError:
    return UnsafeInputError(
        "The file uses parameter entities ('%name;') in its DOCTYPE; they are refused, as they serve "
        "to build DTDs from pieces, often fetched from elsewhere.",
        format="xml", reason="parameter_entity", line=_line(data, pos),
    )


def _bomb(name: bytes, why: str, line: int) -> UnsafeInputError:
    return UnsafeInputError(
        f"The entity '{name.decode('utf-8', 'replace')}' {why}; entity expansion is refused beyond "
        f"{MAX_ENTITY_BYTES // 1024} KB per entity, {MAX_ENTITIES_BYTES // 1024} KB for all of them "
        f"and {MAX_ENTITY_NESTING} levels of references, the marks of an entity bomb.",
        format="xml", reason="entity_expansion", entity=name.decode("utf-8", "replace"), line=line,
    )


def _expand_entities(entities: dict[bytes, tuple[bytes, int]], data: bytes) -> dict[bytes, bytes]:
    """The replacement text of every internal entity, fully expanded, within the bounds."""
    done: dict[bytes, bytes] = {}
    total = 0

    def expand(name: bytes, chain: tuple[bytes, ...]) -> bytes:
        nonlocal total
        if name in done:
            return done[name]
        value, pos = entities[name]
        if name in chain:
            raise _bomb(name, "refers to itself", _line(data, pos))
        if len(chain) >= MAX_ENTITY_NESTING:
            raise _bomb(name, f"nests references more than {MAX_ENTITY_NESTING} levels deep", _line(data, pos))
        text = _CHAR_REF.sub(_char, value)
        pieces, size, last = [], 0, 0
        for m in _ENTITY_REF.finditer(text):
            ref = m.group(1)
            if ref in _PREDEFINED or ref not in entities:
                continue
            inner = expand(ref, chain + (name,))
            pieces += [text[last:m.start()], inner]
            size += m.start() - last + len(inner)
            last = m.end()
            if size > MAX_ENTITY_BYTES:
                raise _bomb(name, f"expands to more than {MAX_ENTITY_BYTES // 1024} KB", _line(data, pos))
        pieces.append(text[last:])
        result = b"".join(pieces)
        if len(result) > MAX_ENTITY_BYTES:
            raise _bomb(name, f"expands to more than {MAX_ENTITY_BYTES // 1024} KB", _line(data, pos))
        total += len(result)
        if total > MAX_ENTITIES_BYTES:
            raise _bomb(name, f"brings the entities to more than {MAX_ENTITIES_BYTES // 1024} KB", _line(data, pos))
        done[name] = result
        return result

    for name in entities:
        expand(name, ())
    return done


def _char(m: re.Match) -> bytes:
    code = int(m.group(1), 16) if m.group(1) else int(m.group(2))
    try:
        return chr(code).encode("utf-8")
    except (ValueError, UnicodeEncodeError):
        return m.group(0)


def _substitute(data: bytes, pos: int, expanded: dict[bytes, bytes]) -> bytes:
    """The document from pos on with every reference to an internal entity replaced, bounded."""
    limit = len(data) + MAX_ENTITIES_BYTES
    grown = 0
    # any name, looked up: an alternation of every entity's name costs its length at every '&'
    reference = _ENTITY_REF

    def replace(m: re.Match) -> bytes:
        nonlocal grown
        value = expanded.get(m.group(1))
        if value is None:
            return m.group(0)  # predefined (&amp;), or undeclared: the XML parser says so
        grown += len(value)
        if grown > limit:
            raise _bomb(m.group(1), f"is referenced so often that the file would grow past {limit // 1024} KB",
                        _line(data, data.find(m.group(0), pos)))
        return value

    # CDATA keeps references as written; so do comments, but only when a value could end one
    # early, as skipping OWL API's comment before every entity costs more than replacing in it
    opener = re.compile(rb"<!--|<!\[CDATA\[" if any(b"--" in v for v in expanded.values()) else rb"<!\[CDATA\[")
    pieces = []
    while True:
        m = opener.search(data, pos)
        end = m.start() if m else len(data)
        pieces.append(reference.sub(replace, data[pos:end]))
        if m is None:
            break
        close = data.find(b"-->" if m.group() == b"<!--" else b"]]>", m.end())
        stop = len(data) if close < 0 else close + 3
        pieces.append(data[m.start():stop])
        pos = stop
    return b"".join(pieces)


class _Refused(Exception):
    """Raised inside expat's callbacks to stop it."""


def _check_xml(data: bytes, fmt: str) -> None:
    """Well-formedness with a line number, and bounded nesting, before any parser runs."""
    if fmt == "rdfxml":
        _check_attributes(data, fmt)  # first: the cheapest refusal, of the most expensive files to check
        _check_xml_fast(data, fmt)
        _check_namespaces(data, fmt)
    # OWL/XML goes to py-horned-owl, whose stack the exact check in _parse_owl protects.


class _NoEvents:
    """An lxml parser target without callbacks: libxml2 checks the document at C speed."""

    def close(self) -> None:
        return None


def _check_xml_fast(data: bytes, fmt: str) -> None:
    """Well-formedness and nesting within libxml2's MAX_XML_DEPTH, without a Python call per element.

    pyoxigraph only slows down with depth (it does not crash), so its files need not be held to
    MAX_NESTING; three times faster than expat with callbacks on large files.
    """
    parser = etree.XMLParser(target=_NoEvents(), encoding="utf-8", resolve_entities=False, no_network=True,
                             load_dtd=False, huge_tree=False)
    try:
        etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        line, column = exc.position if exc.position else (None, None)
        message = re.sub(r",? line \d+, column \d+.*$", "", str(exc.msg or exc)).strip().rstrip(".")
        if "Excessive depth" in message:
            raise _too_deep(fmt, line, limit=MAX_XML_DEPTH) from None
        if "XML_PARSE_HUGE" in message or "Resource limit exceeded" in message:
            raise UploadTooLargeError(
                f"The {FORMATS[fmt]} file holds a name, attribute value or text longer than the XML parser reads "
                f"at once, {MAX_XML_TOKEN_BYTES:,} bytes (line {line}); such files are refused.",
                format=fmt, reason="token_too_long", limit_bytes=MAX_XML_TOKEN_BYTES, line=line,
            ) from None
        where = f" at line {line}, column {column}" if line else ""
        fields = {"line": line, "column": column} if line else {}
        raise OntologyParseError(
            f"The {FORMATS[fmt]} file is not well-formed XML: {message}{where}.", format=fmt, tried=[fmt], **fields
        ) from None


# An element's attributes all lie between its '<' and the next one ('<' is not allowed in attribute
# values), so a stretch with fewer '=' than the limit cannot hold too many; this finds the others
# at C speed, each '<' scanned only up to the next.
_MANY_EQUALS = re.compile(rb"<(?>(?:[^<=]*+=){%d})" % (MAX_XML_ATTRIBUTES + 1))
_ATTRIBUTE = re.compile(rb"""[\s"'][^\s<>=/"']++\s*+=\s*+(?:"[^"<]*+"|'[^'<]*+')""")
_TAG = re.compile(rb"""<[^\s<>!?/]++(?:[^<>"']++|"[^"<]*+"|'[^'<]*+')*+""")
_XML_LITERAL = re.compile(rb"""parseType\s*+=\s*+["']Literal["']""")
_NAMESPACE = re.compile(rb"""\sxmlns(?::[^\s=<>]*+)?\s*+=\s*+(?:"[^"<]*+"|'[^'<]*+')""")


_NOT_LT_EQ = bytes(b for b in range(256) if b not in b"<=")


def _most_equals(data: bytes) -> int:
    """The most '=' between one '<' and the next: with the others deleted, the longest gap between two '<'."""
    kept = np.frombuffer(data.translate(None, _NOT_LT_EQ), dtype=np.uint8)
    starts = np.flatnonzero(kept == 60)
    if not len(starts):
        return 0
    return int((np.diff(starts, append=len(kept)) - 1).max())


def _check_attributes(data: bytes, fmt: str) -> None:
    """Refuse an element with more than MAX_XML_ATTRIBUTES attributes: pyoxigraph reads them in quadratic time."""
    if _most_equals(data) <= MAX_XML_ATTRIBUTES:
        return  # no stretch the regex below could match: found at C speed, several times faster than it
    pos = 0
    while m := _MANY_EQUALS.search(data, pos):
        tag = _TAG.match(data, m.start())
        # counting stops past the limit: the regex engine holds the GIL, and a hostile element may be megabytes
        count = sum(1 for _ in islice(_ATTRIBUTE.finditer(tag.group()), MAX_XML_ATTRIBUTES + 1)) if tag else 0
        if count > MAX_XML_ATTRIBUTES:
            line = _line(data, m.start())
            raise UnsafeInputError(
                f"The {FORMATS[fmt]} file has an element with more than {MAX_XML_ATTRIBUTES} attributes and "
                f"namespace declarations (line {line}); such elements are refused, as the parser "
                "slows down with the square of their number.",
                format=fmt, reason="attributes", limit=MAX_XML_ATTRIBUTES, line=line,
            )
        pos = m.end()


class _Declarations:
    """An lxml parser target that follows the namespace declarations in scope; lxml calls it for those alone."""

    def __init__(self) -> None:
        self.sizes: list[int] = []  # the size of each declaration in scope, innermost last
        self.in_scope = self.deepest = self.copied = self.depth = 0
        self.literal: int | None = None  # the depth of the open rdf:parseType="Literal" element

    def start_ns(self, prefix: str | None, uri: str) -> None:
        size = len(prefix or "") + len(uri) + 10  # ' xmlns:p=""'
        self.sizes.append(size)
        self.in_scope += size
        self.deepest = max(self.deepest, len(self.sizes))

    def end_ns(self, prefix: str | None) -> None:
        self.in_scope -= self.sizes.pop()

    def close(self) -> None:
        return None


class _Scopes(_Declarations):
    """The declarations in scope, and what XML literals copy of them: called for every element too."""

    def start(self, tag: str, attrib: dict) -> None:
        self.depth += 1
        if self.literal is None:
            if attrib.get(f"{{{RDF}}}parseType") == "Literal":
                self.literal = self.depth
        elif self.depth == self.literal + 1:
            self.copied += self.in_scope  # each element at the top of an XML literal gets every declaration

    def end(self, tag: str) -> None:
        if self.literal == self.depth:
            self.literal = None
        self.depth -= 1


def _check_namespaces(data: bytes, fmt: str) -> None:
    """Refuse more than MAX_XML_NAMESPACES declarations in scope at once, and XML literals that copy
    more than MAX_XML_LITERAL_BYTES of them; both make pyoxigraph's time or output grow as a product.
    """
    # plain finds first, at C speed: most files have no XML literal, and many say parseType="Collection" often
    literal = b"parseType" in data and b"Literal" in data and _XML_LITERAL.search(data) is not None
    if not literal and data.count(b"xmlns") <= MAX_XML_NAMESPACES:
        return
    declared = [len(m) for m in _NAMESPACE.findall(data)]
    literals = literal and sum(declared) * data.count(b"<") > MAX_XML_LITERAL_BYTES
    if len(declared) <= MAX_XML_NAMESPACES and not literals:
        return  # the bounds over the whole file hold, so they hold in every scope: no need to follow them
    # many declarations, each on an element of its own, are common in converted files: without XML literals
    # only the declarations need following, and lxml then calls no Python code for the elements
    scopes = _Scopes() if literal else _Declarations()
    parser = etree.XMLParser(target=scopes, encoding="utf-8", resolve_entities=False, no_network=True,
                             load_dtd=False, huge_tree=False)
    etree.fromstring(data, parser)  # well-formed, as _check_xml_fast found
    if scopes.deepest > MAX_XML_NAMESPACES:
        raise UnsafeInputError(
            f"The {FORMATS[fmt]} file has {scopes.deepest} namespace declarations in scope at once, more than "
            f"{MAX_XML_NAMESPACES}; such files are refused, as the parser slows down with their number on "
            "every element.",
            format=fmt, reason="namespaces", limit=MAX_XML_NAMESPACES,
        )
    if scopes.copied > MAX_XML_LITERAL_BYTES:
        raise UnsafeInputError(
            f"The {FORMATS[fmt]} file's XML literals (rdf:parseType=\"Literal\") would copy "
            f"{scopes.copied} bytes of namespace declarations, one copy per element, more than "
            f"{MAX_XML_LITERAL_BYTES // (1024 * 1024)} MiB; declare fewer namespaces around them.",
            format=fmt, reason="xml_literal", limit_bytes=MAX_XML_LITERAL_BYTES,
        )


def _check_xml_exact(data: bytes, fmt: str) -> None:
    """Well-formedness with a line number, and nesting within MAX_NESTING exactly (expat, a call per element)."""
    parser = xml.parsers.expat.ParserCreate("UTF-8")  # the bytes are UTF-8, whatever the declaration says
    depth = 0

    def start(name, attributes):
        nonlocal depth
        depth += 1
        if depth > MAX_NESTING:
            raise _Refused("nesting")

    def end(name):
        nonlocal depth
        depth -= 1

    def doctype(*args):
        raise _Refused("doctype")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = doctype
    try:
        parser.Parse(data, True)
    except _Refused as exc:
        line = parser.CurrentLineNumber
        if str(exc) == "nesting":
            raise _too_deep(fmt, line) from None
        raise UnsafeInputError(
            f"The file has a DOCTYPE after other content (line {line}); it is refused.", format=fmt, line=line
        ) from None
    except xml.parsers.expat.ExpatError as exc:
        what = xml.parsers.expat.ErrorString(exc.code)
        raise OntologyParseError(
            f"The {FORMATS[fmt]} file is not well-formed XML: {what} at line {exc.lineno}, column {exc.offset + 1}.",
            format=fmt, line=exc.lineno, column=exc.offset + 1, tried=[fmt],
        ) from None


def _too_deep(fmt: str, line: int | None = None, *, limit: int = MAX_NESTING) -> UnsafeInputError:
    where = f" (line {line})" if line else ""
    fields = {"line": line} if line else {}
    return UnsafeInputError(
        f"The {FORMATS[fmt]} file nests deeper than {limit} levels{where}; such nesting is refused, "
        "as it can crash or stall the parsers.",
        format=fmt, reason="nesting", limit_depth=limit, **fields,
    )


# ---- nesting of the text syntaxes

_STRINGS = re.compile(rb'"(?:[^"\\]++|\\.)*+"')
_STRINGS_IRIS_COMMENTS = re.compile(rb'"(?:[^"\\]++|\\.)*+"|<[^<>"\s]*+>|#[^\n]*+')
_BRACKETS = {kept: bytes(b for b in range(256) if b not in kept) for kept in (b"()", b"{}[]")}
_STEP = np.zeros(256, dtype=np.int8)
_STEP[list(b"({[")] = 1
_STEP[list(b")}]")] = -1


def _bracket_depth(data: bytes, brackets: bytes, strip: re.Pattern = _STRINGS_IRIS_COMMENTS) -> int:
    """The deepest nesting of brackets outside strings, IRIs and comments."""
    only = strip.sub(b"", data).translate(None, _BRACKETS[brackets])
    if not only:
        return 0
    return int(np.cumsum(_STEP[np.frombuffer(only, dtype=np.uint8)], dtype=np.int32).max())


_OMN_TOKENS = re.compile(
    rb'"(?:[^"\\]++|\\.)*+"|<[^<>"\s]*+>|[(),]|\b(?:some|only|min|max|exactly|and|or)\b'
    rb"|(?<![A-Za-z])[A-Za-z]++:(?=\s)"  # from a word's start only: else each letter of a long name starts a scan
)


def _manchester_depth(data: bytes) -> int:
    """The deepest nesting of a Manchester file: brackets plus chains like 'p some q some C'."""
    chains = [0]
    depth = deepest = 0
    for m in _OMN_TOKENS.finditer(data):
        token = m.group()
        if token == b"(":
            chains.append(0)
            depth += 1
        elif token == b")":
            if len(chains) > 1:
                depth -= 1 + chains.pop()
        elif token in (b",", b"and", b"or") or token.endswith(b":"):
            depth -= chains[-1]
            chains[-1] = 0
        elif token[0] not in b'"<':
            chains[-1] += 1
            depth += 1
        deepest = max(deepest, depth)
        if deepest > MAX_NESTING:
            break
    return deepest


# ---- parsing


def _parse(fmt: str, data: bytes, lang_strings: bool = True, *, strict: bool = False,
           rename: bool = False) -> tuple[_Read, dict[str, str]]:
    """The triples and prefixes of the file read as fmt; OntologyParseError when it does not parse."""
    if fmt in _HORNED:
        return _parse_owl(fmt, data)
    if fmt == "jsonld" and _bracket_depth(data, b"{}[]", _STRINGS) > MAX_NESTING:
        raise _too_deep(fmt)
    lenient = fmt == "rdfxml" and not strict and _lenient_safe(data)
    # a JSON-LD blank node id may be any string, and an rdf:nodeID one N-Triples cannot hold: given new labels,
    # always for the one, and for the other when one is found
    parser = ox.parse(input=data, format=_RDF_FORMATS[fmt], base_iri=BASE_IRI, lenient=lenient,
                      rename_blank_nodes=rename or fmt == "jsonld")
    quads: Iterable = parser
    if fmt == "n3":  # N3 formulas are quoted, not asserted
        quads = (q.triple for q in parser if q.graph_name == ox.DefaultGraph())
    elif fmt in _NAMED_GRAPHS:  # the triples of every graph, as one
        quads = (q.triple for q in parser)
    try:
        # parsed and written again as N-Triples by pyoxigraph in one go: the pass below reads lines, not objects
        read = _read(_ntriples(quads), lang_strings=lang_strings, check_terms=lenient,
                     blank_labels=fmt == "rdfxml" and not rename)
    except _UncheckedTerm:
        return _parse(fmt, data, lang_strings, strict=True, rename=rename)  # which says where the file is wrong
    except _BlankLabel:
        return _parse(fmt, data, lang_strings, strict=strict, rename=True)
    except SyntaxError as exc:
        message = re.sub(r"\s*\(line \d+\)$", "", str(exc))
        if "LoadDocumentCallback" in message or "remote context" in message:
            raise UnsafeInputError(
                "The JSON-LD file refers to a remote @context; remote contexts are never fetched, so put "
                "the context in the file.",
                format=fmt, reason="remote_context",
            ) from None
        fields = {"line": exc.lineno} if exc.lineno else {}
        if exc.offset:
            fields["column"] = exc.offset
        raise OntologyParseError(f"The {FORMATS[fmt]} file does not parse: {message}.", format=fmt, **fields) from None
    except (ValueError, OSError) as exc:
        raise OntologyParseError(f"The {FORMATS[fmt]} file does not parse: {exc}.", format=fmt) from None
    prefixes = dict(parser.prefixes) if fmt != "rdfxml" else _xml_prefixes(data)
    return read, prefixes


def _xml_prefixes(data: bytes) -> dict[str, str]:
    """The namespace prefixes declared in the first kilobytes of an XML file."""
    head = data[:_HEAD].decode("utf-8", "replace")
    return {m.group(1) or "": m.group(2) for m in re.finditer(r"""xmlns(?::([\w.-]+))?\s*=\s*["']([^"']*)["']""", head)}


def _parse_owl(fmt: str, data: bytes) -> tuple[_Read, dict[str, str]]:
    """An OWL/XML, functional, Manchester or OBO file read by py-horned-owl, turned into RDF triples."""
    if fmt == "ofn":
        depth = _bracket_depth(data, b"()")
    elif fmt == "omn":
        depth = _manchester_depth(data)
    else:
        if fmt == "owlxml":
            _check_xml_exact(data, fmt)
        depth = 0  # measured exactly just now for OWL/XML; OBO stanzas do not nest
    if depth > MAX_NESTING:
        raise _too_deep(fmt)
    text = data.decode("utf-8")
    if text.startswith("\ufeff"):
        text = text[1:]
    if fmt == "omn":
        _check_general_axioms(text)
    try:
        ontology = pyhornedowl.open_ontology_from_string(text, _HORNED[fmt])
        rdf = ontology.save_to_string("rdf")
        prefixes = {k: v for k, v in dict(ontology.prefix_mapping).items() if isinstance(v, str)}
    except MemoryError:
        raise
    except BaseException as exc:  # py-horned-owl's Rust panics arrive as BaseException
        if not isinstance(exc, Exception) and type(exc).__name__ != "PanicException":
            raise
        raise _horned_error(fmt, exc, len(data)) from None
    rdf_bytes = rdf.encode("utf-8")
    try:
        try:
            read = _read_translation(rdf_bytes, lenient=_lenient_safe(rdf_bytes))
        except _UncheckedTerm:  # the strict parse of the same translation says where it is wrong
            read = _read_translation(rdf_bytes, lenient=False)
    except SyntaxError as exc:
        raise OntologyParseError(
            f"The {FORMATS[fmt]} file was read, but its RDF translation does not parse: {exc}.", format=fmt
        ) from None
    return read, prefixes


def _read_translation(rdfxml: bytes, *, lenient: bool, rename: bool = False) -> _Read:
    """The one pass over py-horned-owl's RDF/XML translation of a file, parsed leniently (and checked) or not."""
    quads = ox.parse(input=rdfxml, format=ox.RdfFormat.RDF_XML, lenient=lenient, rename_blank_nodes=rename)
    try:
        return _read(_ntriples(quads), lang_strings=True, check_terms=lenient, blank_labels=not rename)
    except _BlankLabel:  # an anonymous individual's nodeID that ends in '.'
        return _read_translation(rdfxml, lenient=lenient, rename=True)


# py-horned-owl reads what follows this comment in a Manchester file as functional-syntax axioms
_GENERAL_AXIOMS = re.compile(r"^[ \t]*# General axioms", re.M)


def _check_general_axioms(text: str) -> None:
    """Refuse a Manchester file whose '# General axioms' block does not parse.

    py-horned-owl parses the rest of the file after that comment as functional-syntax axioms and,
    when they do not parse, drops them with only a warning on stderr: a truncated or hand-edited
    file would load with its end silently missing.
    """
    marker = _GENERAL_AXIOMS.search(text)
    if marker is None:
        return
    wrapped = "Ontology(\n" + text[marker.end():] + "\n)"
    try:
        pyhornedowl.open_ontology_from_string(wrapped, "ofn")
    except MemoryError:
        raise
    except BaseException as exc:
        if not isinstance(exc, Exception) and type(exc).__name__ != "PanicException":
            raise
        error = _horned_error("ofn", exc, len(wrapped))
        start = text.count("\n", 0, marker.start()) + 1
        span = re.search(r"ByteSpan\((\d+)\.\.", str(exc))  # validity errors give a byte offset, not a line
        if "line" in error.fields:
            fields = {"line": start + error.fields["line"] - 2}
        elif span:
            fields = {"line": start + wrapped.encode()[:int(span.group(1))].count(b"\n") - 1}
        else:
            fields = {"line": start}
        detail = error.message.split(": ", 1)[-1] if ": " in error.message else error.message
        if "undefined prefix" in str(exc):
            detail = ("it uses a prefixed name, and this block is read without the file's prefixes; "
                      "write full IRIs there.")
        raise OntologyParseError(
            f"The Manchester syntax file's '# General axioms' block (from line {start}) does not parse as "
            f"functional-syntax axioms, at line {fields['line']}: {detail}",
            format="omn", **fields,
        ) from None


def _out_of_memory(fmt: str, exc: MemoryError) -> UploadTooLargeError:
    """A parser's MemoryError as a refusal: a token over pyoxigraph's buffer, or a file too large to read here."""
    if "buffer maximal size" in str(exc):
        return UploadTooLargeError(
            f"The {FORMATS[fmt]} file holds a token (a literal, an IRI or a name) longer than the parser reads at "
            f"once, {MAX_TOKEN_BYTES // (1024 * 1024)} MiB; such files are refused.",
            format=fmt, reason="token_too_long", limit_bytes=MAX_TOKEN_BYTES,
        )
    return UploadTooLargeError(
        f"The {FORMATS[fmt]} file needs more memory to read than this server has to spare; it is refused.",
        format=fmt, reason="memory",
    )


def _horned_error(fmt: str, exc: BaseException, size: int) -> OntologyParseError:
    """py-horned-owl's debug-formatted error as a sentence with line and column where it gives them."""
    raw = str(exc)
    fields: dict = {}
    where = ""
    position = re.search(r"line_col: Pos\(\((\d+), (\d+)\)\)", raw)
    if position:
        fields = {"line": int(position.group(1)), "column": int(position.group(2))}
        where = f" at line {fields['line']}, column {fields['column']}"
    offset = re.search(r"location: Pos\((\d+)\)", raw)
    expected = re.search(r"positives: \[([^\]]*)\]", raw)
    found = re.search(r'line: "((?:[^"\\]|\\.)*)"', raw)
    if offset and int(offset.group(1)) >= size - 1:
        detail = "the file ends in the middle of an axiom"
    elif expected and expected.group(1).strip():
        names = ["the rest of an IRI" if n.startswith("RFC3987") else n for n in expected.group(1).split(", ")]
        detail = "expected " + " or ".join(dict.fromkeys(names[:6]))
    else:
        detail = re.sub(r"^Failed to open ontology:\s*", "", raw)[:200]
    if found:
        detail += ", in: " + found.group(1).replace('\\"', '"').strip()[:120]
    return OntologyParseError(f"The {FORMATS[fmt]} file does not parse{where}: {detail}.", format=fmt, **fields)


# the predicates of the graph's triples, numbered once: every Columns shares the numbering
PREDICATES = sorted(_RELEVANT)
_PREDICATE_IDS = {p: i for i, p in enumerate(PREDICATES)}


@dataclass
class _Links:
    """The links between blank nodes, for the nesting check: those of the rows in the Columns (which are in
    the file's order), and those of the other triples, each with the number of rows before it."""

    columns: Columns
    blank: list[int]  # the ids of the blank nodes
    others: list[tuple[bytes, bytes, int]]
    ids: dict[bytes, int]


@dataclass
class _Read:
    ntriples: bytes  # the triples as N-Triples, without duplicates, in the file's order
    links: _Links
    ontology_iri: str | None
    imports: list[str]
    columns: Columns


def read_columns(triples: Iterable[ox.Triple]) -> Columns:
    """The Columns of triples read elsewhere, keeping none of them."""
    with paused_gc():
        return _read(_ntriples(triples), keep=False).columns


def _ntriples(quads: Iterable) -> bytes:
    """Quads of the default graph, or triples, written as N-Triples by pyoxigraph."""
    out = ox.serialize(quads, format=ox.RdfFormat.N_TRIPLES)
    assert out is not None  # given no output, it returns the bytes
    return out


def read_columns_file(path: str | os.PathLike, *, chunk_bytes: int = 8 << 20) -> Columns:
    """The Columns of an N-Triples file without duplicates (such as a stored copy), read in chunks."""
    reader = _LineReader(keep=False)
    with paused_gc(), open(path, "rb") as f:
        rest = b""
        while chunk := f.read(chunk_bytes):
            chunk = rest + chunk
            cut = chunk.rfind(b"\n") + 1
            rest = chunk[cut:]
            reader.feed(chunk[:cut])
        if rest.strip():
            reader.feed(rest + b"\n")
    return reader.columns()


_LANG_STRING_END = f'"^^<{RDF}langString> .\n'.encode()
# the terms as _tokens gives them: each with the space after it
_PREDICATE_TERMS = {f"<{p}> ".encode(): i for p, i in _PREDICATE_IDS.items()}
_ONTOLOGY, _IMPORTS_TERM = OWL + "Ontology", f"<{OWL}imports> ".encode()
_LITERAL_LINE = b"<a:s> <a:p> "
# a literal as pyoxigraph writes it without escapes: "value", "value"@language or "value"^^<datatype>
_SIMPLE_LITERAL = r'^"(?P<value>[^"\\]*)"(?:@(?P<language>[a-zA-Z]+(?:-[a-zA-Z0-9]+)*)|\^\^<(?P<datatype>[^>]+)>)?$'
_IRI, _IRI_END, _BLANK, _LITERAL, _SPACE, _DOT, _NEWLINE = (ord(c) for c in '<>_" .\n')


def _read(ntriples: bytes, *, lang_strings: bool = False, keep: bool = True, check_terms: bool = False,
          blank_labels: bool = False) -> _Read:
    """The one pass over a file's triples, as N-Triples: duplicates dropped, rdf:langString literals
    without a language made plain strings, the links between blank nodes kept for the nesting check,
    the ontology header read, and the triples the graph uses numbered into Columns; with check_terms,
    the lines' shape and each distinct IRI and language tag checked (_UncheckedTerm when one is bad); with
    blank_labels, each blank node's label (_BlankLabel when one ends in '.', which no N-Triples label may)."""
    if lang_strings and _LANG_STRING_END in ntriples:
        # OWL API writes them; the RDF/XML parser lets them through, but N-Triples, Turtle and SPARQL
        # refuse them, so the stored copy could not be read back. A quote followed by this can only end a line.
        ntriples = ntriples.replace(_LANG_STRING_END, b'" .\n')
    reader = _LineReader(keep=keep, check_terms=check_terms, dedupe=keep, blank_labels=blank_labels)
    reader.feed(ntriples)
    if reader.duplicates:  # most files have no duplicate
        kept = list(dict.fromkeys(ntriples.split(b"\n")[:-1]))
        ntriples = b"\n".join(kept) + b"\n" if kept else b""
        reader = _LineReader(keep=keep, check_terms=check_terms, blank_labels=blank_labels)
        reader.feed(ntriples)
    columns = reader.columns()
    links = _Links(columns, reader.blank_ids, reader.links, reader.blank_terms() if reader.links else {})
    return _Read(ntriples, links, reader.ontology_iri, reader.imports, columns)


def _tokens(ntriples: bytes) -> pa.Array | None:
    """The terms of N-Triples lines ("s p o .\\n" each, as pyoxigraph writes them) as one Arrow array over the same
    bytes, without a copy: four items a line, "s ", "p ", "o " (each with the space after it) and ".\\n"; None
    when a line has not that shape (only a lenient parse's broken IRI makes one)."""
    data = np.frombuffer(ntriples, dtype=np.uint8)
    # a raw newline only ends a line in N-Triples (in a literal it is written \\n)
    ends = np.flatnonzero(data == _NEWLINE)
    kind, width = (pa.large_binary(), np.int64) if len(ntriples) >= 1 << 31 else (pa.binary(), np.int32)
    n = len(ends)
    if not n:
        return pa.array([], type=kind)
    starts = np.empty(n, dtype=np.int64)
    starts[0], starts[1:] = 0, ends[:-1] + 1
    # the first two spaces of each line end its subject and its predicate, in which none can be
    spaces = np.flatnonzero(data == _SPACE)
    first = np.searchsorted(spaces, starts)
    if first[-1] + 1 >= len(spaces):  # the last line has fewer than two (the lines' firsts never go down)
        return None
    one, two = spaces[first], spaces[first + 1]
    before = np.maximum(ends - 2, 0)
    if not ((one > starts) & (two > one + 1) & (two + 1 < before)
            & (data[ends - 1] == _DOT) & (data[before] == _SPACE)).all():
        return None
    offsets = np.empty(4 * n + 1, dtype=width)
    offsets[0:4 * n:4], offsets[1::4], offsets[2::4], offsets[3::4] = starts, one + 1, two + 1, ends - 1
    offsets[4 * n] = ends[-1] + 1
    return pa.Array.from_buffers(kind, 4 * n, [None, pa.py_buffer(offsets), pa.py_buffer(ntriples)])


def _first_bytes(tokens: pa.Array, *, last: int = 0) -> np.ndarray:
    """The first byte of each item of a binary Arrow array, or with last=k its k-th from the end; 0 for an item
    too short."""
    out = np.zeros(len(tokens), dtype=np.uint8)
    if not len(tokens):
        return out
    _, offsets, data = tokens.buffers()
    width = np.int64 if pa.types.is_large_binary(tokens.type) else np.int32
    bounds = np.frombuffer(offsets, dtype=width)[tokens.offset:tokens.offset + len(tokens) + 1].astype(np.intp)
    filled = bounds[1:] - bounds[:-1] >= max(last, 1)
    if filled.any():
        out[filled] = np.frombuffer(data, dtype=np.uint8)[(bounds[1:] - last if last else bounds[:-1])[filled]]
    return out


def _lenient_safe(data: bytes) -> bool:
    """Whether RDF/XML may be read by pyoxigraph's lenient parser (a quarter quicker), its terms checked after.

    Lenient, it checks no IRI or language tag, and a bad one is then found in the lines: an IRI may even hold
    a line break and so end its line early, but what follows it then makes no line of its own, for want of
    a '<' to begin the predicate's IRI. An IRI only gets a '<' from a reference (&lt;, &#60;): the XML check
    refuses one written in an attribute value. So a file with any is read strictly, and so is one with an
    xml:base, which the lenient parser takes as it is: an invalid base would not show in the IRIs made from it.
    """
    if b"xml:base" in data:
        return False
    first = data.find(b"&")  # one byte is found at memchr's speed, most files have none
    return first < 0 or _LT_OR_CHARACTER.search(data, first) is None


_LT_OR_CHARACTER = re.compile(rb"&(?:lt;|#)")
# a literal as an N-Triples writer writes a valid one: its quotes and backslashes escaped, then a tag or a datatype
_LITERAL_TOKEN = r'^"(?:[^"\\\n\r]|\\.)*"(?:@[a-zA-Z]+(?:-[a-zA-Z0-9]+)*|\^\^<[^<>"{}|^`\\\x00-\x20]*>)?$'


class _UncheckedTerm(Exception):
    """A term of a lenient parse that is not valid: an IRI, a language tag, or a line it broke."""


class _BlankLabel(Exception):
    """A blank node's label that N-Triples cannot hold: an RDF/XML rdf:nodeID may end in '.', no N-Triples label
    may, and pyoxigraph writes the label as it is, so the stored copy would not read back."""


def _check_iris(iris: Iterable[str]) -> None:
    """Each IRI valid as pyoxigraph's strict parsers have it."""
    try:
        for iri in iris:
            ox.NamedNode(iri)
    except ValueError:
        raise _UncheckedTerm from None


def _check_terms(terms: pa.Array, first: np.ndarray, last: np.ndarray, names: list[bytes], s: np.ndarray, o: np.ndarray,
                 s_first: np.ndarray, o_first: np.ndarray, used: np.ndarray) -> np.ndarray:
    """What the numbering of a lenient parse's lines does not check: that each line is an IRI or a blank node,
    an IRI and a term; its predicates; every literal's language tag or datatype. The codes (in terms) of the
    IRIs of the rows the graph does not use are left to check."""
    iri_s, iri_o, literal = s_first == _IRI, o_first == _IRI, o_first == _LITERAL
    if not ((iri_s | (s_first == _BLANK)).all() and (iri_o | literal | (o_first == _BLANK)).all()
            and (last[s[iri_s]] == _IRI_END).all() and (last[o[iri_o]] == _IRI_END).all()
            and all(p[:1] == b"<" and p[-2:] == b"> " for p in names)):
        raise _UncheckedTerm
    _check_iris(t[1:-2].decode() for t in names)
    others = ~used
    unchecked = np.zeros(len(terms), dtype=bool)
    unchecked[s[others & iri_s]] = True
    unchecked[o[others & iri_o]] = True
    if not literal.any():
        return unchecked
    # each literal once: the dictionary holds every distinct one
    literals = pc.binary_slice(terms.filter(pa.array(first == _LITERAL)), 0, -1)
    if not pc.all(pc.match_substring_regex(literals, _LITERAL_TOKEN)).as_py():
        raise _UncheckedTerm  # a quote or a line break inside, or something after it that is no tag or datatype
    # what follows a literal's closing quote, the last quote in it (one inside is written \\")
    tails = pc.list_element(pc.split_pattern(literals, pattern=b'"', max_splits=1, reverse=True), 1)
    try:
        for tail in pc.unique(tails).to_pylist():
            if tail.startswith(b"@"):
                ox.Literal("", language=tail[1:].decode())
            elif tail.startswith(b"^^<") and tail.endswith(b">"):
                ox.NamedNode(tail[3:-1].decode())
            elif tail:
                raise _UncheckedTerm
    except ValueError:
        raise _UncheckedTerm from None
    return unchecked


# odd 64-bit constants mixing a row's three codes into one key, for the quick test for duplicate rows
_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F), np.uint64(0x165667B19E3779F9))


class _LineReader:
    """Columns, blank-node links and the header, from N-Triples lines fed in one or more batches, read
    with Arrow and numpy rather than a Python step per line: each batch's terms coded once by Arrow's
    hash table, then every step on the integer codes."""

    def __init__(self, *, keep: bool, check_terms: bool = False, dedupe: bool = False,
                 blank_labels: bool = False) -> None:
        self.keep, self.check_terms, self.dedupe, self.blank_labels = keep, check_terms, dedupe, blank_labels
        self.terms: list = []  # id -> IRI (str), Literal, or None for a blank node
        self.named: dict[str, int] = {}
        self.blank_ids: list[int] = []
        self._known: list[pa.Array] = []  # the IRIs and blank nodes (N-Triples bytes) numbered so far
        self._known_ids: list[np.ndarray] = []  # and their ids
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # subject, predicate, object ids
        self.rows = 0
        # the links from a blank node to another by a triple the graph does not use, and the rows before each;
        # the others are rows of the Columns
        self.links: list[tuple[bytes, bytes, int]] = []
        self.ontology_iri: str | None = None
        self.imports: list[str] = []
        self.count = self.literal_bytes = 0
        self.duplicates = False  # with dedupe: whether a batch may repeat a line (then read it again, deduplicated)

    def feed(self, ntriples: bytes) -> None:
        """Read a batch of whole N-Triples lines, as pyoxigraph writes them."""
        values = _tokens(ntriples)
        if values is None:  # a line of fewer than three terms: only a lenient parse's broken IRI makes one
            if self.check_terms:
                raise _UncheckedTerm
            raise pa.ArrowInvalid("An N-Triples line without a subject, a predicate and an object.")
        n = len(values) // 4
        self.count += n
        if not n:
            return
        coded = pc.dictionary_encode(values)
        terms = coded.dictionary
        codes = coded.indices.to_numpy()
        s, p, o = codes[0::4], codes[1::4], codes[2::4]
        if self.dedupe:
            key = s.astype(np.uint64) * _MIX[0] + p.astype(np.uint64) * _MIX[1] + o.astype(np.uint64) * _MIX[2]
            if len(pc.unique(pa.array(key))) != n:  # most files have no duplicate; a clash of keys only costs time
                self.duplicates = True
                return
        first = _first_bytes(terms)
        last = _first_bytes(terms, last=2)  # the byte before the space after each term: both checks read it
        if self.blank_labels and ((first == _BLANK) & (last == _DOT)).any():
            raise _BlankLabel
        predicates = np.flatnonzero(np.bincount(p, minlength=len(terms)))
        names = terms.take(pa.array(predicates)).to_pylist()
        pid_of = np.full(len(terms), -1, dtype=np.int16)
        pid_of[predicates] = [_PREDICATE_TERMS.get(name, -1) for name in names]
        pid = pid_of[p]
        used = pid >= 0
        s_first, o_first = first[s], first[o]
        unchecked = _check_terms(terms, first, last, names, s, o, s_first, o_first, used) if self.check_terms else None
        if not used.all():
            imports = int(predicates[names.index(_IMPORTS_TERM)]) if _IMPORTS_TERM in names else -1
            self._other_rows(terms, s, o, s_first, o_first, used, imports, p)
            s, o, pid, o_first = s[used], o[used], pid[used], o_first[used]
        literal = o_first == _LITERAL
        earlier = len(self._known)  # the batches numbered before this one
        s_ids, o_ids, numbered = self._number(terms, s, o, literal)
        if unchecked is not None:
            unchecked[numbered] = False  # checked as they were numbered
            unused_iris = terms.filter(pa.array(unchecked))
            if len(unused_iris) and earlier:  # those earlier batches numbered are not checked again
                known = pa.concat_arrays(self._known[:earlier])
                unused_iris = unused_iris.filter(pc.invert(pc.is_in(unused_iris, known)))
            _check_iris(t[1:-2].decode() for t in unused_iris.to_pylist())
        self._rows.append((s_ids, pid, o_ids))
        self.rows += len(s_ids)

    def _other_rows(self, terms: pa.Array, s: np.ndarray, o: np.ndarray, s_first: np.ndarray, o_first: np.ndarray,
                    used: np.ndarray, imports: int, p: np.ndarray) -> None:
        """The links between blank nodes and the owl:imports of the rows the graph does not use."""
        if imports >= 0:
            named_import = (p == imports) & (o_first == _IRI)
            self.imports += [iri[1:-2].decode() for iri in terms.take(pa.array(o[named_import])).to_pylist()]
        if self.keep:
            link = ~used & (o_first == _BLANK) & (s_first == _BLANK)
            if link.any():
                before = self.rows + np.cumsum(used) - used  # the rows of the Columns before each
                ends = (pc.binary_slice(terms.take(pa.array(side[link])), 0, -1).to_pylist() for side in (s, o))
                self.links += zip(*ends, before[link].tolist(), strict=True)

    def _number(self, terms: pa.Array, s: np.ndarray, o: np.ndarray,
                literal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ids of the subjects and objects (codes in terms) of the rows, numbered in the order they first come
        (subject, then object, row by row), each literal a term of its own; the new terms added to terms; and
        the codes of the IRIs and blank nodes numbered."""
        m, base = len(s), len(self.terms)
        if not m:
            return np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int64)
        # the sequence s0 o0 s1 o1 ..., its IRIs and blank nodes ranked by Arrow's hash table of their codes
        sequence = np.empty(2 * m, dtype=s.dtype)
        sequence[0::2], sequence[1::2] = s, o
        is_named = np.ones(2 * m, dtype=bool)
        is_named[1::2] = ~literal
        named_pos = np.flatnonzero(is_named)
        coded = pc.dictionary_encode(pa.array(sequence[named_pos]))
        order = coded.dictionary.to_numpy()  # the codes in terms, in the order they first come
        ranks = coded.indices.to_numpy().astype(np.int64)
        fresh = np.ones(len(order), dtype=bool)
        known_id = np.zeros(len(order), dtype=np.int64)
        if self._known:
            before = pc.index_in(terms.take(pa.array(order)), value_set=pa.concat_arrays(self._known))
            seen = before.is_valid().to_numpy(zero_copy_only=False)
            fresh = ~seen
            known_id[seen] = np.concatenate(self._known_ids)[before.filter(before.is_valid()).to_numpy()]
        # Arrow ranks the codes in the order they first come, so a rank above all before it is a term's first
        running = np.maximum.accumulate(ranks)
        first = np.ones(len(ranks), dtype=bool)
        first[1:] = running[1:] > running[:-1]
        first_pos = named_pos[first]  # of rank 0, 1, 2, ...
        new = np.zeros(2 * m, dtype=np.int64)
        new[first_pos[fresh]] = 1
        literal_pos = np.flatnonzero(literal) * 2 + 1
        new[literal_pos] = 1
        new_id = base + np.cumsum(new) - 1  # the id of the term new at each position
        term_id = np.where(fresh, new_id[first_pos], known_id)
        ids = np.empty(2 * m, dtype=np.int64)
        ids[named_pos] = term_id[ranks]
        ids[literal_pos] = new_id[literal_pos]
        added = self._add(terms.take(pa.array(order[fresh])), term_id[fresh], int(new.sum()))
        self._literals(terms, o[literal], new_id[literal_pos] - base, added)
        self.terms += added
        return ids[0::2].astype(np.int32), ids[1::2].astype(np.int32), order

    def _add(self, terms: pa.Array, ids: np.ndarray, count: int) -> list:
        """The count new terms' list (literals left None), the IRIs among them noted in named."""
        self._known.append(terms)
        self._known_ids.append(ids)
        added: list = [None] * count
        first = _first_bytes(terms)
        iri = first == _IRI
        base = len(self.terms)
        iri_ids = ids[iri].tolist()
        iris = pc.binary_slice(terms.filter(pa.array(iri)), 1, -2).cast(pa.string()).to_pylist()
        for i, name in zip(iri_ids, iris, strict=True):
            added[i - base] = name
        self.named.update(zip(iris, iri_ids, strict=True))
        if self.check_terms:
            _check_iris(iris)
        self.blank_ids += ids[first == _BLANK].tolist()
        return added

    def _literals(self, terms: pa.Array, codes: np.ndarray, at: np.ndarray, added: list) -> None:
        """The literals of the codes (in terms) made pyoxigraph Literals, at their places in added: one object
        for each distinct literal, however often it comes."""
        if not len(codes):
            return
        distinct, which = np.unique(codes, return_inverse=True)
        tokens = pc.binary_slice(terms.take(pa.array(distinct)), 0, -1)  # without the space after each
        self.literal_bytes += int(pc.binary_length(tokens).to_numpy()[which].sum())
        made: list = [None] * len(tokens)
        simple = pc.match_substring_regex(tokens, _SIMPLE_LITERAL).to_numpy(zero_copy_only=False)
        if simple.any():
            parts = pc.extract_regex(tokens.filter(pa.array(simple)).cast(pa.string()), _SIMPLE_LITERAL)
            values, languages, datatypes = (parts.field(name).to_numpy(zero_copy_only=False).tolist()
                                            for name in ("value", "language", "datatype"))
            make, named = ox.Literal, dict[str, ox.NamedNode]()
            for i, value, language, datatype in zip(np.flatnonzero(simple).tolist(), values, languages, datatypes,
                                                    strict=True):
                if language:
                    made[i] = make(value, language=language)
                elif datatype:
                    kind = named.get(datatype)
                    if kind is None:
                        kind = named[datatype] = ox.NamedNode(datatype)
                    made[i] = make(value, datatype=kind)
                else:
                    made[i] = make(value)
        if not simple.all():
            # the others (escapes, directions) read by pyoxigraph, each behind the same short subject and predicate
            lines = pc.binary_join_element_wise(_LITERAL_LINE, tokens.filter(pa.array(~simple)), b" .\n", b"")
            try:
                objects = [t.object for t in ox.parse(b"".join(lines.to_numpy(zero_copy_only=False)),
                                                       format=ox.RdfFormat.N_TRIPLES)]
            except SyntaxError:
                if self.check_terms:  # a lenient parse's broken literal: the strict parse says where
                    raise _UncheckedTerm from None
                raise
            for i, literal in zip(np.flatnonzero(~simple).tolist(), objects, strict=True):
                made[i] = literal
        for i, k in zip(at.tolist(), which.tolist(), strict=True):
            added[i] = made[k]

    def blank_terms(self) -> dict[bytes, int]:
        """The id of each blank node (N-Triples bytes) numbered so far."""
        out: dict[bytes, int] = {}
        for terms, ids in zip(self._known, self._known_ids, strict=True):
            blank = _first_bytes(terms) == _BLANK
            named = pc.binary_slice(terms.filter(pa.array(blank)), 0, -1)  # without the space after each
            out.update(zip(named.to_pylist(), ids[blank].tolist(), strict=True))
        return out

    def columns(self) -> Columns:
        """The Columns of everything fed."""
        if self._rows:
            s, p, o = (np.concatenate(part) for part in zip(*self._rows, strict=True))
        else:
            s = o = np.zeros(0, dtype=np.int32)
            p = np.zeros(0, dtype=np.int16)
        terms = self.terms
        blank = np.zeros(len(terms), dtype=bool)
        blank[self.blank_ids] = True
        # the header: the first IRI typed owl:Ontology
        ontology = self.named.get(_ONTOLOGY)
        if ontology is not None:
            for row in np.flatnonzero((p == _PREDICATE_IDS[RDF + "type"]) & (o == ontology)):
                subject = terms[s[row]]
                if isinstance(subject, str):
                    self.ontology_iri = subject
                    break
        return Columns(terms, self.named, array("i", s.astype(np.int32).tobytes()),
                       array("h", p.astype(np.int16).tobytes()), array("i", o.astype(np.int32).tobytes()),
                       self.count, self.literal_bytes, blank)


_REST_ID = _PREDICATE_IDS[RDF + "rest"]
# The quick bound's rounds, each a pass over the links: at most 4 * MAX_NESTING (a list of more cells takes
# more, and is rare), fewer for many links, so that giving up costs little beside the exact count.
_MAX_ROUNDS = 4 * MAX_NESTING
_MAX_ROUND_LINKS = 4_000_000


def _nesting_depth(links: _Links) -> int:
    """The nesting of the blank nodes as _blank_depth counts it, or a bound of it when the bound is within
    MAX_NESTING.

    The bound is the longest weighted path, a level per link but rdf:rest, found with numpy by relaxing every
    link at once until nothing changes: exact where the links have no cycle, never less than _blank_depth's
    count where they have one. When it does not settle within its rounds (a cycle that adds levels, a very long
    list) or exceeds the limit, _blank_depth counts exactly.
    """
    columns = links.columns
    blank = np.zeros(len(columns.terms), dtype=bool)
    blank[links.blank] = True
    s = np.frombuffer(columns.s, dtype=np.int32)
    o = np.frombuffer(columns.o, dtype=np.int32)
    p = np.frombuffer(columns.p, dtype=np.int16)
    rows = np.flatnonzero(blank[s] & blank[o])
    others = [(links.ids.get(a, a), links.ids.get(b, b)) for a, b, _ in links.others]
    if not len(rows) and not others:
        return 0
    extra: dict[bytes, int] = {}  # blank nodes of no row: numbered after the terms
    src = np.concatenate([s[rows], np.array([_number(a, extra, len(blank)) for a, _ in others], dtype=np.int32)])
    dst = np.concatenate([o[rows], np.array([_number(b, extra, len(blank)) for _, b in others], dtype=np.int32)])
    weight = np.concatenate([(p[rows] != _REST_ID).astype(np.int32), np.ones(len(others), dtype=np.int32)])
    order = np.argsort(src, kind="stable")
    src, dst, weight = src[order], dst[order], weight[order]
    starts = np.flatnonzero(np.concatenate([[True], src[1:] != src[:-1]]))
    heads = src[starts]
    depth = np.zeros(len(blank) + len(extra), dtype=np.int32)
    for _ in range(max(2 * MAX_NESTING, min(_MAX_ROUNDS, _MAX_ROUND_LINKS // len(src)))):
        longest = np.zeros_like(depth)
        longest[heads] = np.maximum.reduceat(depth[dst] + weight, starts)
        if np.array_equal(longest, depth):
            deepest = int(depth.max())
            if deepest <= MAX_NESTING:
                return deepest
            break
        depth = longest
    return _blank_depth(_chains(links, rows.tolist(), p))


def _number(node: int | bytes, extra: dict[bytes, int], start: int) -> int:
    """The id of a blank node: its term id, or a number after the terms for one that only other triples name."""
    if isinstance(node, int):
        return node
    found = extra.get(node)
    if found is None:
        found = extra[node] = start + len(extra)
    return found


def _chains(links: _Links, rows: list[int], p: np.ndarray) -> dict:
    """The links between blank nodes as _blank_depth reads them, in the file's order: blank node -> (the blank
    node it links to, whether a level is added)."""
    columns, ids = links.columns, links.ids
    s, o, rest = columns.s, columns.o, _REST_ID
    chains: dict = {}
    others = iter(links.others)
    other = next(others, None)
    for r in rows:
        while other is not None and other[2] <= r:  # the triple came before row r
            chains.setdefault(ids.get(other[0], other[0]), []).append((ids.get(other[1], other[1]), True))
            other = next(others, None)
        chains.setdefault(s[r], []).append((o[r], int(p[r]) != rest))
    while other is not None:
        chains.setdefault(ids.get(other[0], other[0]), []).append((ids.get(other[1], other[1]), True))
        other = next(others, None)
    return chains


def _blank_depth(chains: dict) -> int:
    """The longest chain of blank nodes, a level per link but rdf:rest (a list's members share its level)."""
    done: dict[bytes, int] = {}
    for root in chains:
        if root in done:
            continue
        best = {root: 0}
        stack = [(root, iter(chains[root]), 0)]  # without recursion: the chains may be as long as the file
        while stack:
            node, todo, step = stack[-1]
            for child, link in todo:
                if child in done:
                    best[node] = max(best[node], done[child] + link)
                elif child not in chains:  # a blank node linking to no other, most of them: nothing to follow
                    if link and best[node] < 1:
                        best[node] = 1
                elif child not in best:  # a child still on the stack closes a cycle, which adds nothing
                    best[child] = 0
                    stack.append((child, iter(chains.get(child, ())), link))
                    break
            else:
                stack.pop()
                done[node] = best.pop(node)
                if stack:
                    parent = stack[-1][0]
                    best[parent] = max(best[parent], done[node] + step)
    return max(done.values(), default=0)
