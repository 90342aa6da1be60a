"""The OpenAPI 3.1 document of the JSON API."""

from __future__ import annotations

from copy import deepcopy

from ..core.ontologies.loading import FORMATS

_NAME = {"type": "string", "minLength": 1, "maxLength": 200}
_DIMS = {
    "type": ["array", "null"],
    "items": {"type": "number", "exclusiveMinimum": 0, "maximum": 10},
    "minItems": 3,
    "maxItems": 3,
    "description": "x, y, z in metres; overrides the knowledge base's default.",
}
_MATCH = {
    "type": "object",
    "required": ["input", "iri", "label", "score"],
    "properties": {
        "input": {"type": ["string", "null"]},
        "iri": {"type": ["string", "null"]},
        "name": {"type": "string"},
        "label": {"type": ["string", "null"]},
        "matched": {"type": "string"},
        "score": {"type": "number", "minimum": 0, "maximum": 100},
    },
}
_OBJECT = {
    "oneOf": [
        {"type": "null"},
        {
            "type": "object",
            "required": ["iri", "label", "dimensions", "dimensions_source"],
            "properties": {
                **_MATCH["properties"],
                "dimensions": {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "dimensions_source": {"enum": ["knowledge base", "request", None]},
            },
        },
    ]
}
_RADIUS = {
    "oneOf": [
        {"type": "null"},
        {
            "type": "object",
            "required": ["upper", "lower"],
            "properties": {"upper": {"type": "number"}, "lower": {"type": "number", "minimum": 0}},
        },
    ]
}
_ERROR = {
    "type": "object",
    "required": ["error"],
    "properties": {
        "error": {
            "type": "object",
            "required": ["code", "message"],
            "properties": {
                "code": {"type": "string", "pattern": "^[a-z][a-z0-9_]*$"},
                "message": {"type": "string", "minLength": 1},
                "field": {"type": "string"},
                "input": {"type": "string"},
                "suggestions": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "required": ["label", "iri", "score"],
                        "properties": {"label": {"type": "string"}, "iri": {"type": "string"}, "score": {"type": "number"}},
                    },
                },
                "signature": {"type": "array", "items": {"type": "string"}},
                "supported": {"type": "array", "items": {"type": "array", "items": {"type": "string"}}},
                "task": {"type": "string"},
                "line": {"type": "integer", "minimum": 1},
                "column": {"type": "integer", "minimum": 1},
                "keyword": {"type": "string"},
                "limit_s": {"type": "number"},
                "limit_bytes": {"type": "integer"},
                "limit_depth": {"type": "integer"},
                "limit_mb": {"type": ["integer", "null"]},
                "exit_code": {"type": ["integer", "null"]},
                "maximum": {"type": "number"},
                "format": {"type": ["string", "null"], "description": "The syntax the file was read as, or looked like."},
                "tried": {"type": "array", "items": {"type": "string"}, "description": "The syntaxes tried, best guess first."},
                "formats": {"type": "array", "items": {"type": "string"}},
                "reason": {
                    "enum": ["external_entity", "external_dtd", "parameter_entity", "entity_expansion", "nesting", "remote_context"],
                    "description": "Why an unsafe input was refused.",
                },
                "entity": {"type": "string"},
                "id": {"type": "string"},
                "motion": {"type": "string", "description": "The motion the tool does not fit (infeasible_motion)."},
                "action_radius": {"type": "object", "properties": {"upper": {"type": "number"}, "lower": {"type": "number"}}},
                "container_extent_m": {"type": "number"},
                "tool_extent_m": {"type": "number"},
                "limit": {"type": "integer", "description": "How many simulations the queue holds (queue_full)."},
                "status": {"enum": ["queued", "running", "done", "failed"]},
                "phase": {"type": "string", "description": "The phase of a simulation that failed."},
                "phases": {"type": "array", "items": {"type": "object"}},
            },
        }
    },
}
_TERM = {
    "type": "object",
    "required": ["iri", "name", "label"],
    "properties": {
        "iri": {"type": "string"},
        "name": {"type": "string"},
        "label": {"type": "string"},
        "synonyms": {"type": "array", "items": {"type": "string"}},
        "verb_forms": {"type": "array", "items": {"type": "string"}},
        "type": {"type": "string"},
        "dimensions": {"type": ["array", "null"], "items": {"type": "number"}},
    },
}

_SPARQL_TERM = {
    "type": "object",
    "required": ["type", "value"],
    "properties": {
        "type": {"enum": ["uri", "literal", "bnode", "triple"]},
        "value": {"type": ["string", "object"], "description": "A string; for a triple term, its subject, predicate and object."},
        "xml:lang": {"type": "string"},
        "its:dir": {"enum": ["ltr", "rtl"]},
        "datatype": {"type": "string"},
    },
}

_DOCUMENT = {
    "openapi": "3.1.0",
    "info": {
        "title": "Mixing knowledge base API",
        "version": "1.0.0",
        "description": "Which motion a kitchen robot should make to mix, with which parameters and action radii.",
    },
    "paths": {
        "/api/infer": {
            "post": {
                "operationId": "infer",
                "summary": "Infer the motions, parameters, action radii and task tree of a mixing task.",
                "requestBody": {
                    "required": True,
                    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/InferRequest"}}},
                },
                "responses": {
                    "200": {
                        "description": "The inferred plan.",
                        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/InferResponse"}}},
                    },
                    "400": {"$ref": "#/components/responses/Error"},
                    "413": {"$ref": "#/components/responses/Error"},
                    "415": {"$ref": "#/components/responses/Error"},
                    "422": {"$ref": "#/components/responses/Error"},
                    "503": {"$ref": "#/components/responses/Error"},
                },
            }
        },
        "/api/vocabulary": {
            "get": {
                "operationId": "vocabulary",
                "summary": "The tasks, ingredients, tools, containers and motions the knowledge base knows.",
                "responses": {
                    "200": {
                        "description": "The vocabulary.",
                        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Vocabulary"}}},
                    }
                },
            }
        },
        "/api/ontologies": {
            "post": {
                "operationId": "uploadOntology",
                "summary": "Upload an ontology file in any syntax read (RDF/XML, Turtle, N-Triples, N3, JSON-LD, TriG, OWL/XML, functional, Manchester, OBO).",
                "description": (
                    "The syntax is recognised by content first, file name second. owl:imports are listed, never fetched; "
                    "external entities and DTDs, parameter entities, entity bombs and nesting over 64 levels are refused "
                    "(422 unsafe_input). The id is unguessable; this client's session remembers it for the list."
                ),
                "requestBody": {
                    "required": True,
                    "content": {
                        "multipart/form-data": {
                            "schema": {
                                "type": "object",
                                "required": ["file"],
                                "properties": {"file": {"type": "string", "format": "binary", "description": "The ontology file; its name is kept for display only."}},
                            },
                            "encoding": {"file": {"contentType": "application/octet-stream"}},
                        }
                    },
                },
                "responses": {
                    "201": {
                        "description": "The ontology was read and kept.",
                        "headers": {"Location": {"description": "The ontology's URL.", "schema": {"type": "string"}}},
                        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Ontology"}}},
                    },
                    "400": {"$ref": "#/components/responses/Error"},
                    "413": {"$ref": "#/components/responses/Error"},
                    "415": {"$ref": "#/components/responses/Error"},
                    "422": {"$ref": "#/components/responses/Error"},
                },
            },
            "get": {
                "operationId": "listOntologies",
                "summary": "The bundled mixing ontology, then the ontologies this client uploaded.",
                "responses": {
                    "200": {
                        "description": "The ontologies, mixing first.",
                        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/OntologyList"}}},
                    }
                },
            },
        },
        "/api/ontologies/{id}": {
            "parameters": [{"name": "id", "in": "path", "required": True, "schema": {"type": "string"}, "description": "The ontology's id; the bundled one is mixing."}],
            "get": {
                "operationId": "getOntology",
                "summary": "One ontology's record; anyone with the id may read it.",
                "responses": {
                    "200": {"description": "The ontology.", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Ontology"}}}},
                    "404": {"$ref": "#/components/responses/Error"},
                },
            },
            "delete": {
                "operationId": "deleteOntology",
                "summary": "Delete an uploaded ontology; the bundled mixing ontology is locked (409).",
                "responses": {
                    "204": {"description": "Deleted."},
                    "404": {"$ref": "#/components/responses/Error"},
                    "409": {"$ref": "#/components/responses/Error"},
                },
            },
        },
        "/api/ontologies/{id}/sparql": {
            "post": {
                "operationId": "sparql",
                "summary": "Run one read-only SPARQL query (ASK, SELECT, CONSTRUCT, DESCRIBE) on an ontology, with a time limit.",
                "description": (
                    "Updates and SERVICE are refused (400 query_refused), as are queries over 100 KB or nested over "
                    "200 brackets deep. A query past its time limit is stopped (422 query_timeout); one that exhausts "
                    "the worker's memory is stopped too (422 query_aborted)."
                ),
                "parameters": [{"name": "id", "in": "path", "required": True, "schema": {"type": "string"}, "description": "The ontology's id; the bundled one is mixing."}],
                "requestBody": {
                    "required": True,
                    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SparqlRequest"}}},
                },
                "responses": {
                    "200": {
                        "description": "The results as SPARQL 1.1 JSON.",
                        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SparqlResults"}}},
                    },
                    "400": {"$ref": "#/components/responses/Error"},
                    "404": {"$ref": "#/components/responses/Error"},
                    "413": {"$ref": "#/components/responses/Error"},
                    "422": {"$ref": "#/components/responses/Error"},
                },
            }
        },
        "/api/openapi.json": {
            "get": {
                "operationId": "openapi",
                "summary": "This document.",
                "responses": {"200": {"description": "The OpenAPI document.", "content": {"application/json": {"schema": {"type": "object"}}}}},
            }
        },
    },
    "components": {
        "responses": {
            "Error": {
                "description": "A request the server cannot answer, with the reason.",
                "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}},
            }
        },
        "schemas": {
            "InferRequest": {
                "type": "object",
                "required": ["task", "ingredients"],
                "additionalProperties": False,
                "examples": [
                    {"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"},
                    {"task": "beat", "ingredients": ["eggs"], "tool": "fork", "container": "small bowl", "reasoner": "hermit"},
                ],
                "properties": {
                    "task": {**_NAME, "description": "A task or verb: stir, Stirred, mixing task, combine."},
                    "ingredients": {"type": "array", "items": _NAME, "minItems": 1, "maxItems": 50},
                    "tool": {"type": ["string", "null"], "minLength": 1, "maxLength": 200},
                    "container": {"type": ["string", "null"], "minLength": 1, "maxLength": 200},
                    "tool_dimensions": _DIMS,
                    "container_dimensions": _DIMS,
                    "reasoner": {"enum": ["fast", "hermit"], "default": "fast"},
                },
            },
            "InferResponse": {
                "type": "object",
                "required": ["task", "ingredients", "tool", "container", "signature", "rule", "motions", "task_tree", "explanation", "warnings"],
                "properties": {
                    "task": _MATCH,
                    "ingredients": {
                        "type": "array",
                        "items": {**_MATCH, "required": [*_MATCH["required"], "type"], "properties": {**_MATCH["properties"], "type": {"type": "string"}}},
                    },
                    "tool": _OBJECT,
                    "container": _OBJECT,
                    "signature": {"type": "array", "items": {"type": "string"}, "minItems": 1},
                    "rule": {
                        "type": "object",
                        "required": ["iri", "name", "text"],
                        "properties": {
                            "iri": {"type": "string"}, "name": {"type": "string"}, "text": {"type": "string"},
                            "source": {"type": "array", "items": {"type": "string"}}, "comment": {"type": "string"},
                        },
                    },
                    "motion": {"type": "object", "required": ["iri", "name"], "properties": {"iri": {"type": "string"}, "name": {"type": "string"}, "label": {"type": "string"}}},
                    "motions": {
                        "type": "array",
                        "minItems": 1,
                        "items": {
                            "type": "object",
                            "required": ["iri", "name", "parameters", "action_radius", "feasible"],
                            "properties": {
                                "iri": {"type": "string"},
                                "name": {"type": "string"},
                                "label": {"type": "string"},
                                "parameters": {"type": "object", "additionalProperties": {"type": "number"}},
                                "action_radius": _RADIUS,
                                "feasible": {"type": ["boolean", "null"]},
                            },
                        },
                    },
                    "feasible": {"type": "boolean"},
                    "task_tree": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "required": ["step", "action", "parameters"],
                            "properties": {"step": {"type": "integer", "minimum": 1}, "action": {"type": "string"}, "parameters": {"type": "object"}},
                        },
                    },
                    "explanation": {"type": "array", "items": {"type": "string"}},
                    "warnings": {"type": "array", "items": {"type": "string"}},
                    "reasoner": {"enum": ["fast", "hermit"]},
                },
            },
            "Vocabulary": {
                "type": "object",
                "required": ["tasks", "ingredient_types", "ingredients", "tools", "containers", "motions"],
                "properties": {
                    "tasks": {"type": "array", "items": _TERM},
                    "ingredient_types": {"type": "array", "items": _TERM},
                    "ingredients": {"type": "array", "items": {**_TERM, "required": [*_TERM["required"], "type"]}},
                    "tools": {"type": "array", "items": _TERM},
                    "containers": {"type": "array", "items": _TERM},
                    "motions": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "required": ["iri", "name", "label", "parameters"],
                            "properties": {
                                "iri": {"type": "string"}, "name": {"type": "string"}, "label": {"type": "string"},
                                "parameters": {"type": "object", "additionalProperties": {"type": "number"}},
                                "parts": {"type": "array", "items": {"type": "string"}},
                            },
                        },
                    },
                },
            },
            "Ontology": {
                "type": "object",
                "required": ["id", "name", "format", "stats", "imports", "ontology_iri", "created"],
                "properties": {
                    "id": {"type": "string", "pattern": "^(mixing|[A-Za-z0-9_-]{22})$"},
                    "name": {"type": "string", "minLength": 1, "description": "The uploaded file's name, for display."},
                    "format": {"enum": list(FORMATS)},
                    "stats": {
                        "type": "object",
                        "required": ["triples", "classes", "individuals", "object_properties", "data_properties", "annotation_properties"],
                        "properties": {
                            k: {"type": "integer", "minimum": 0}
                            for k in ("triples", "classes", "individuals", "object_properties", "data_properties", "annotation_properties")
                        },
                    },
                    "imports": {"type": "array", "items": {"type": "string"}, "description": "owl:imports IRIs, never fetched."},
                    "ontology_iri": {"type": ["string", "null"]},
                    "created": {"type": "string", "format": "date-time"},
                },
            },
            "OntologyList": {
                "type": "object",
                "required": ["ontologies"],
                "properties": {"ontologies": {"type": "array", "items": {"$ref": "#/components/schemas/Ontology"}, "minItems": 1}},
            },
            "SparqlRequest": {
                "type": "object",
                "required": ["query"],
                "additionalProperties": False,
                "properties": {
                    "query": {"type": "string", "minLength": 1, "description": "One query of at most 100 KB (UTF-8)."},
                    "timeout_s": {
                        "type": "number",
                        "exclusiveMinimum": 0,
                        "description": "The time limit in seconds; at most, and by default, the server's SPARQL_TIMEOUT_S (10).",
                    },
                },
            },
            "SparqlResults": {
                "description": (
                    "SPARQL 1.1 Query Results JSON. ASK gives head and boolean. SELECT gives head.vars and "
                    "results.bindings. CONSTRUCT and DESCRIBE give the SELECT shape, one binding per triple over the "
                    "variables subject, predicate and object. truncated is true when rows past the server's "
                    "SPARQL_MAX_ROWS (10000) were cut."
                ),
                "oneOf": [
                    {
                        "type": "object",
                        "required": ["head", "boolean"],
                        "properties": {"head": {"type": "object", "maxProperties": 0}, "boolean": {"type": "boolean"}},
                    },
                    {
                        "type": "object",
                        "required": ["head", "results"],
                        "properties": {
                            "head": {
                                "type": "object",
                                "required": ["vars"],
                                "properties": {"vars": {"type": "array", "items": {"type": "string"}}},
                            },
                            "results": {
                                "type": "object",
                                "required": ["bindings"],
                                "properties": {
                                    "bindings": {"type": "array", "items": {"type": "object", "additionalProperties": _SPARQL_TERM}},
                                },
                            },
                            "truncated": {"const": True},
                        },
                    },
                ],
            },
            "Error": _ERROR,
        },
    },
}


# ---- the graph, search and query builder

_ID = {"name": "id", "in": "path", "required": True, "schema": {"type": "string"}, "description": "The ontology's id; the bundled one is mixing."}
_ERRORS = {"400": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}}


def _json(ref: str, description: str) -> dict:
    return {"description": description, "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{ref}"}}}}


_GRAPH_PATHS = {
    "/api/ontologies/{id}/graph": {
        "get": {
            "operationId": "graph",
            "summary": "The compact graph in vis-network's shape: named classes, class expressions as AND/OR/NOT/ONE OF nodes, restrictions as labelled edges, never a blank node.",
            "parameters": [_ID, {"name": "views", "in": "query", "required": False, "schema": {"type": "string", "pattern": "^((classes|individuals|properties)(,(classes|individuals|properties))*)?$"},
                                 "description": "Comma-separated extra views: individuals, properties (classes are always shown; empty means classes only)."}],
            "responses": {"200": _json("Graph", "Nodes with server-computed positions, edges, the groups for a legend, and stats."), **_ERRORS},
        }
    },
    "/api/ontologies/{id}/search": {
        "get": {
            "operationId": "search",
            "summary": "Named classes matching q, best first (exact, prefix, word, then fuzzy), each with its parents and children.",
            "parameters": [_ID, {"name": "q", "in": "query", "required": False, "schema": {"type": "string", "maxLength": 200}},
                           {"name": "limit", "in": "query", "required": False, "schema": {"type": "integer", "minimum": 1, "maximum": 100}}],
            "responses": {"200": _json("SearchResults", "The hits."), **_ERRORS},
        }
    },
    "/api/ontologies/{id}/query/subjects": {
        "get": {
            "operationId": "querySubjects",
            "summary": "Classes that have at least one outgoing edge, optionally filtered by a label prefix or word.",
            "parameters": [_ID, {"name": "q", "in": "query", "required": False, "schema": {"type": "string", "maxLength": 200}},
                           {"name": "limit", "in": "query", "required": False, "schema": {"type": "integer", "minimum": 1, "maximum": 5000}}],
            "responses": {"200": _json("Subjects", "The subjects."), **_ERRORS},
        }
    },
    "/api/ontologies/{id}/query/predicates": {
        "get": {
            "operationId": "queryPredicates",
            "summary": "The predicates on a subject's outgoing edges (the subject may be a class or an expression node).",
            "parameters": [_ID, {"name": "subject", "in": "query", "required": True, "schema": {"type": "string", "minLength": 1}}],
            "responses": {"200": _json("Predicates", "The predicates with how many objects each has."), **_ERRORS},
        }
    },
    "/api/ontologies/{id}/query/objects": {
        "get": {
            "operationId": "queryObjects",
            "summary": "The nodes a subject reaches by a predicate.",
            "parameters": [_ID, {"name": "subject", "in": "query", "required": True, "schema": {"type": "string", "minLength": 1}},
                           {"name": "predicate", "in": "query", "required": True, "schema": {"type": "string", "minLength": 1}}],
            "responses": {"200": _json("Objects", "The objects."), **_ERRORS},
        }
    },
    "/api/ontologies/{id}/query": {
        "post": {
            "operationId": "queryViews",
            "summary": "Chosen triples into views: one for the class hierarchy, one per class expression, each with its subgraph and a SPARQL ASK query that is true on the ontology.",
            "parameters": [_ID],
            "requestBody": {"required": True, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/QueryRequest"}}}},
            "responses": {"200": _json("QueryViews", "The views."), **_ERRORS, "413": {"$ref": "#/components/responses/Error"},
                          "415": {"$ref": "#/components/responses/Error"}},
        }
    },
}

_VIS_NODE = {
    "type": "object",
    "required": ["id", "label", "group", "kind"],
    "properties": {
        "id": {"type": "string", "not": {"pattern": "^_:"}},
        "label": {"type": "string"},
        "group": {"type": "string"},
        "kind": {"enum": ["class", "thing", "expression", "value", "datatype", "individual", "property"]},
        "iri": {"type": "string"},
        "title": {"type": "string"},
        "shape": {"type": "string"},
        "x": {"type": "number"},
        "y": {"type": "number"},
    },
}
_VIS_EDGE = {
    "type": "object",
    "required": ["id", "from", "to", "label", "kind"],
    "properties": {
        "id": {"type": "string"}, "from": {"type": "string"}, "to": {"type": "string"}, "label": {"type": "string"},
        "kind": {"enum": ["subClassOf", "equivalentClass", "implicit", "restriction", "operand", "type", "subPropertyOf"]},
        "dashes": {"type": "boolean"}, "arrows": {"type": "string"},
    },
}
_BRIEF = {"type": "object", "required": ["id", "label"], "properties": {"id": {"type": "string"}, "label": {"type": "string"}}}
_PICK = {
    "type": "object",
    "required": ["id", "label", "kind", "group"],
    "properties": {"id": {"type": "string"}, "label": {"type": "string"}, "kind": {"type": "string"}, "group": {"type": "string"}, "iri": {"type": ["string", "null"]}},
}
_TRIPLE = {
    "type": "object",
    "required": ["subject", "predicate", "object"],
    "properties": {"subject": {"type": "string"}, "predicate": {"type": "string"}, "object": {"type": "string"}},
}
_GRAPH_SCHEMAS = {
    "Graph": {
        "type": "object",
        "required": ["nodes", "edges", "groups", "stats"],
        "properties": {
            "nodes": {"type": "array", "items": _VIS_NODE},
            "edges": {"type": "array", "items": _VIS_EDGE},
            "groups": {"type": "object", "additionalProperties": {"type": "object", "required": ["label"], "properties": {"label": {"type": "string"}, "iri": {"type": "string"}, "classes": {"type": "integer"}}}},
            "stats": {"type": "object", "required": ["triples", "classes", "nodes", "edges"], "additionalProperties": {"type": "integer"}},
        },
    },
    "SearchResults": {
        "type": "object",
        "required": ["query", "hits"],
        "properties": {
            "query": {"type": "string"},
            "hits": {"type": "array", "items": {
                "type": "object",
                "required": ["id", "label", "score", "match", "parents", "children"],
                "properties": {
                    "id": {"type": "string"}, "label": {"type": "string"}, "iri": {"type": ["string", "null"]}, "group": {"type": "string"},
                    "score": {"type": "number"}, "match": {"enum": ["exact", "prefix", "word", "fuzzy"]},
                    "parents": {"type": "array", "items": _BRIEF}, "children": {"type": "array", "items": _BRIEF},
                },
            }},
        },
    },
    "Subjects": {"type": "object", "required": ["subjects"], "properties": {"subjects": {"type": "array", "items": _PICK}}},
    "Predicates": {
        "type": "object",
        "required": ["subject", "predicates"],
        "properties": {"subject": {"type": "string"}, "predicates": {"type": "array", "items": {
            "type": "object", "required": ["predicate", "kind", "objects"],
            "properties": {"predicate": {"type": "string"}, "kind": {"type": "string"}, "objects": {"type": "integer", "minimum": 1}},
        }}},
    },
    "Objects": {
        "type": "object",
        "required": ["subject", "predicate", "objects"],
        "properties": {"subject": {"type": "string"}, "predicate": {"type": "string"}, "objects": {"type": "array", "items": _PICK}},
    },
    "QueryRequest": {
        "type": "object",
        "required": ["triples"],
        "properties": {"triples": {"type": "array", "items": _TRIPLE, "minItems": 1, "maxItems": 200}},
    },
    "QueryViews": {
        "type": "object",
        "required": ["views"],
        "properties": {"views": {"type": "array", "items": {
            "type": "object",
            "required": ["kind", "title", "nodes", "edges", "triples", "sparql"],
            "properties": {
                "kind": {"enum": ["hierarchy", "expression"]}, "title": {"type": "string"},
                "nodes": {"type": "array", "items": _VIS_NODE}, "edges": {"type": "array", "items": _VIS_EDGE},
                "triples": {"type": "array", "items": _TRIPLE}, "sparql": {"type": "string", "pattern": "ASK"},
            },
        }}},
    },
}

_DOCUMENT["paths"].update(_GRAPH_PATHS)
_DOCUMENT["components"]["schemas"].update(_GRAPH_SCHEMAS)


# ---- simulations

_SIM_ID = {"name": "id", "in": "path", "required": True, "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-]{22}$"},
           "description": "The simulation's id, from POST /api/simulations."}
_SIM_ERROR = {"oneOf": [{"type": "null"}, _ERROR["properties"]["error"]]}
_SIM_PATHS = {
    "/api/simulations": {
        "post": {
            "operationId": "createSimulation",
            "summary": "Infer the plan, then run it on a simulated Panda in headless pybullet, in a worker process of its own.",
            "description": (
                "The request is an inference request (as /api/infer) with optional settings. Bad requests answer at once "
                "with the inference's errors; a tool that does not fit its motion answers 422 infeasible_motion with the "
                "numbers unless settings.force is true. The container is held by a fixture (a fixed constraint) in place "
                "of a second arm. When the queue is full: 429 queue_full."
            ),
            "requestBody": {"required": True, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SimulationRequest"}}}},
            "responses": {
                "202": {
                    "description": "Queued; poll status_url.",
                    "headers": {"Location": {"description": "The status URL.", "schema": {"type": "string"}}},
                    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SimulationCreated"}}},
                },
                "400": {"$ref": "#/components/responses/Error"},
                "413": {"$ref": "#/components/responses/Error"},
                "415": {"$ref": "#/components/responses/Error"},
                "422": {"$ref": "#/components/responses/Error"},
                "429": {"$ref": "#/components/responses/Error"},
            },
        }
    },
    "/api/simulations/{id}": {
        "get": {
            "operationId": "getSimulation",
            "summary": "A simulation's status and progress; its result once done, its error once failed.",
            "parameters": [_SIM_ID],
            "responses": {
                "200": {"description": "The simulation.", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Simulation"}}}},
                "404": {"$ref": "#/components/responses/Error"},
            },
        }
    },
    "/api/simulations/{id}/{file}": {
        "get": {
            "operationId": "getSimulationFile",
            "summary": "A finished simulation's snapshot (PNG), trajectory plot (SVG, planned and executed) or waypoints (CSV).",
            "parameters": [_SIM_ID, {"name": "file", "in": "path", "required": True,
                                     "schema": {"enum": ["snapshot.png", "trajectory.svg", "planned.csv", "executed.csv"]}}],
            "responses": {
                "200": {"description": "The file.", "content": {
                    "image/png": {"schema": {"type": "string", "contentEncoding": "binary"}},
                    "image/svg+xml": {"schema": {"type": "string"}},
                    "text/csv": {"schema": {"type": "string"}},
                }},
                "404": {"$ref": "#/components/responses/Error"},
            },
        }
    },
}
_POINTS = {"type": "array", "items": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}}
_SIM_SCHEMAS = {
    "SimulationRequest": {
        "type": "object",
        "required": ["task", "ingredients"],
        "additionalProperties": False,
        "properties": {
            **_DOCUMENT["components"]["schemas"]["InferRequest"]["properties"],
            "settings": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "force": {"type": "boolean", "default": False, "description": "Run a motion the tool does not fit, to see the contacts."},
                    "density": {"type": "number", "exclusiveMinimum": 0, "maximum": 1000, "description": "Waypoints per metre of path (default 250)."},
                    "repetitions": {"type": "integer", "minimum": 1, "maximum": 10, "description": "Repetitions of each motion (default per motion)."},
                },
            },
        },
    },
    "SimulationCreated": {
        "type": "object",
        "required": ["id", "status_url"],
        "properties": {"id": {"type": "string"}, "status_url": {"type": "string"}},
    },
    "Simulation": {
        "type": "object",
        "required": ["id", "status", "progress", "result", "error"],
        "properties": {
            "id": {"type": "string"},
            "status": {"enum": ["queued", "running", "done", "failed"]},
            "progress": {"type": "number", "minimum": 0, "maximum": 1},
            "phase": {"type": ["string", "null"], "description": "The phase running or last done."},
            "result": {"oneOf": [{"type": "null"}, {"$ref": "#/components/schemas/SimulationResult"}]},
            "error": _SIM_ERROR,
        },
    },
    "SimulationResult": {
        "type": "object",
        "required": ["motions", "metrics", "phases", "snapshot_url", "plot_url"],
        "properties": {
            "motions": {"type": "array", "items": {"type": "string"}, "minItems": 1},
            "feasible": {"type": "boolean"},
            "forced": {"type": "boolean"},
            "metrics": {
                "type": "object",
                "required": ["tracking_error_mm", "tool_container_contacts", "max_radius_m", "waypoints", "sim_time_s", "wall_time_s"],
                "properties": {
                    "tracking_error_mm": {
                        "type": "object", "required": ["mean", "max"],
                        "properties": {"mean": {"type": "number", "minimum": 0}, "max": {"type": "number", "minimum": 0}},
                        "description": "Distance of the executed tool tip from the planned waypoint, at every waypoint.",
                    },
                    "tool_container_contacts": {"type": "integer", "minimum": 0, "description": "Simulation steps with contact between tool and container."},
                    "max_radius_m": {"type": "number", "minimum": 0, "description": "Largest distance of the executed tip from the container's axis while mixing."},
                    "waypoints": {"type": "integer", "minimum": 1},
                    "sim_time_s": {"type": "number", "minimum": 0},
                    "wall_time_s": {"type": "number", "minimum": 0},
                    "realtime_factor": {"type": "number"},
                    "planned_max_radius_m": {"type": "number"},
                    "container_moved_mm": {"type": "number"},
                },
            },
            "phases": {"type": "array", "items": {
                "type": "object",
                "required": ["name", "ok", "wall_time_s"],
                "properties": {
                    "name": {"type": "string"}, "ok": {"type": "boolean"}, "wall_time_s": {"type": "number", "minimum": 0},
                    "sim_time_s": {"type": "number"}, "contacts": {"type": "integer"}, "task_tree_step": {"type": "integer"},
                    "reason": {"type": "string"},
                },
            }},
            "setup": {"type": "object", "description": "The robot, the fixture holding the container, the tool and container bodies, the settings."},
            "trajectory": {
                "type": "object",
                "required": ["planned", "executed"],
                "properties": {
                    "planned": {"type": "object", "required": ["points", "segments", "motions"], "properties": {"points": _POINTS}},
                    "executed": {**_POINTS, "description": "The tip at each planned waypoint, in the container's frame."},
                },
            },
            "warnings": {"type": "array", "items": {"type": "string"}},
            "snapshot_url": {"type": "string"},
            "plot_url": {"type": "string"},
            "planned_csv_url": {"type": "string"},
            "executed_csv_url": {"type": "string"},
        },
    },
}

_DOCUMENT["paths"].update(_SIM_PATHS)
_DOCUMENT["components"]["schemas"].update(_SIM_SCHEMAS)


def openapi_document() -> dict:
    """A fresh copy of the OpenAPI document."""
    return deepcopy(_DOCUMENT)
