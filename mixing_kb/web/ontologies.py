"""The ontologies blueprint: upload, list, read and delete ontologies; their graph, search and query builder."""

from __future__ import annotations

from flask import Blueprint, current_app, jsonify, request, send_file, session, url_for
from werkzeug.exceptions import RequestEntityTooLarge

from ..core.cache import release_memory
from ..core.errors import NotOwnerError, OntologyNotFoundError, RequestError, UploadTooLargeError
from ..core.models import (
    EntityQuery,
    GraphQuery,
    ObjectsQuery,
    OntologyQuery,
    PredicatesQuery,
    QueryRequest,
    SearchQuery,
    SubjectsQuery,
    TreePathsQuery,
    TreeQuery,
)
from ..core.ontologies.formats import DOWNLOADS
from ..core.ontologies.store import BUNDLED_ID
from .inputs import body, query, size
from .negotiation import choose, not_acceptable
from .security import form_upload

bp = Blueprint("ontologies", __name__, url_prefix="/api/ontologies")

_OWN = "ontologies"  # the session's list of the ids this client uploaded
# a smaller file's garbage is best left to what comes next (its graph), which reuses it: handed back to the OS
# (malloc_trim), it would be faulted in again
_RELEASE_AFTER_BYTES = 16 << 20
_OWN_MAX = 50


def _store():
    return current_app.extensions["ontology_store"]


def _explored(ontology_id: str):
    return current_app.extensions["ontology_explorer"].get(ontology_id)


def _own_ids() -> list[str]:
    ids = session.get(_OWN)
    return [i for i in ids if isinstance(i, str)] if isinstance(ids, list) else []


def _too_large(*, parsing: bool = False) -> UploadTooLargeError:
    limit = current_app.config["MAX_UPLOAD_BYTES"]
    length, most = request.content_length, request.max_content_length
    if parsing and length is not None and (most is None or length <= most):
        # within the size limit, so werkzeug's form limits stopped it: a big text field or very many parts
        memory = request.max_form_memory_size
        over = f" over {size(memory)}" if memory is not None else ""
        return UploadTooLargeError(
            f"The form holds more than the file: a field other than 'file'{over} "
            f"or more than {request.max_form_parts} parts; send the file alone, as the field 'file'.",
            limit_bytes=memory,
        )
    return UploadTooLargeError(f"The upload is larger than the limit of {size(limit)}.", limit_bytes=limit)


def _uploaded_file() -> tuple[bytes, str | None]:
    """The bytes and file name of the form's field 'file', within the upload limit."""
    try:
        upload = request.files.get("file")
    except RequestEntityTooLarge:
        raise _too_large(parsing=True) from None
    if upload is None:
        if request.mimetype == "multipart/form-data" and request.content_length and not request.form:
            # werkzeug drops a whole form whose part headers are not UTF-8, a Latin-1 file name for one
            raise RequestError("The form could not be read or holds no field 'file': send the ontology file as the "
                               "multipart form field 'file', with its file name in UTF-8.", field="file")
        raise RequestError("Send the ontology file as the multipart form field 'file'.", field="file")
    limit = current_app.config["MAX_UPLOAD_BYTES"]
    data = upload.read(limit + 1)
    if len(data) > limit:
        raise _too_large()
    return data, upload.filename


@bp.post("")
@form_upload
def upload_ontology():
    # reading the multipart form is part of the expensive work, so it is admitted too
    with current_app.extensions["admission"]["upload"].admit():
        data, filename = _uploaded_file()
        own = _own_ids()
        record = _store().add(data, filename=filename, among=own)  # the same file again: its record
    if len(data) > _RELEASE_AFTER_BYTES:
        del data
        release_memory()  # the parse of a big file leaves much garbage behind
    again = record.id in own
    if not again:
        session[_OWN] = [*own, record.id][-_OWN_MAX:]
    response = jsonify(record.to_dict())
    response.status_code = 200 if again else 201
    response.headers["Location"] = url_for("ontologies.get_ontology", ontology_id=record.id)
    return response


@bp.get("")
def list_ontologies():
    own = _own_ids()
    records = _store().list(own)
    still = [r.id for r in records if r.id in own]
    if set(still) != set(own):
        session[_OWN] = still
    return jsonify({"ontologies": [r.to_dict() for r in records]})


def _stem(name: str) -> str:
    """The uploaded file's name without its extension ("odd labels.ttl" gives "odd labels"), for a download's."""
    return name.rsplit(".", 1)[0].strip() if "." in name else name.strip()


@bp.get("/<ontology_id>")
def get_ontology(ontology_id: str):
    asked = query(OntologyQuery).format
    record = _store().get(ontology_id)
    fmt = choose(DOWNLOADS, format=asked)
    if fmt is None:
        raise not_acceptable(DOWNLOADS, "An ontology", format=asked)
    if fmt is DOWNLOADS[0]:
        response = jsonify(record.to_dict())
    else:
        path = _store().export(ontology_id, fmt, admission=current_app.extensions["admission"]["upload"])
        response = send_file(path, mimetype=fmt.media_type, as_attachment=True,
                             download_name=f"{_stem(record.name) or record.id}.{fmt.extension}", conditional=True,
                             max_age=0)
        response.content_type = f"{fmt.media_type}; charset=utf-8"  # werkzeug adds the charset to text/* alone
    response.vary.add("Accept")
    return response


@bp.delete("/<ontology_id>")
def delete_ontology(ontology_id: str):
    explorer = current_app.extensions["ontology_explorer"]
    try:
        record = _store().get(ontology_id)
        if record.id != BUNDLED_ID and ontology_id not in _own_ids():
            raise NotOwnerError("Only the session that uploaded an ontology can delete it.", id=ontology_id)
        _store().delete(ontology_id)
    except OntologyNotFoundError:
        explorer.forget(ontology_id)  # another worker deleted it first: this one drops what it kept of it
        raise
    explorer.forget(ontology_id)
    if ontology_id in _own_ids():
        session[_OWN] = [i for i in _own_ids() if i != ontology_id]
    return "", 204


@bp.get("/<ontology_id>/graph")
def ontology_graph(ontology_id: str):
    asked = query(GraphQuery)
    graph = _explored(ontology_id).graph_json(tuple({"classes", *asked.views}), focus=asked.focus,
                                              depth=asked.depth, limit=asked.limit)
    return current_app.response_class(graph, mimetype="application/json")


@bp.get("/<ontology_id>/search")
def ontology_search(ontology_id: str):
    asked = query(SearchQuery)
    hits = _explored(ontology_id).index.search(asked.q, limit=asked.limit, kinds=asked.kinds)
    return jsonify({"query": asked.q, "hits": hits})


@bp.get("/<ontology_id>/query/subjects")
def query_subjects(ontology_id: str):
    asked = query(SubjectsQuery)
    return jsonify({"subjects": _explored(ontology_id).builder.subjects(q=asked.q, limit=asked.limit)})


@bp.get("/<ontology_id>/query/predicates")
def query_predicates(ontology_id: str):
    subject = query(PredicatesQuery).subject
    return jsonify({"subject": subject, "predicates": _explored(ontology_id).builder.predicates(subject)})


@bp.get("/<ontology_id>/query/objects")
def query_objects(ontology_id: str):
    asked = query(ObjectsQuery)
    objects = _explored(ontology_id).builder.objects(asked.subject, asked.predicate)
    return jsonify({"subject": asked.subject, "predicate": asked.predicate, "objects": objects})


@bp.post("/<ontology_id>/query")
def query_views(ontology_id: str):
    triples = [t.model_dump() for t in body(QueryRequest).triples]
    return jsonify({"views": _explored(ontology_id).builder.views(triples)})


@bp.get("/<ontology_id>/tree")
def ontology_tree(ontology_id: str):
    asked = query(TreeQuery)
    return jsonify(_explored(ontology_id).hierarchy.children(asked.parent, offset=asked.offset, limit=asked.limit))


@bp.get("/<ontology_id>/tree/paths")
def ontology_tree_paths(ontology_id: str):
    return jsonify(_explored(ontology_id).hierarchy.paths(query(TreePathsQuery).iri))
@bp.get("/<ontology_id>/entity")
def ontology_entity(ontology_id: str):
    asked = query(EntityQuery)
    explored = _explored(ontology_id)
    details = explored.details(_store().ntriples_path(ontology_id))
    return jsonify(details.entity(asked.id))
