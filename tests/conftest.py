"""Fixtures: the app and client built by the factory, the knowledge base, the shared specs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import backend
from app import create_app
from backend.knowledge import DEFAULT_ONTOLOGY

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("MIXING_SHARED", ROOT.parent / "shared"))


def shared_path(*parts: str) -> Path:
    """A file under ../shared, or a skip naming what is missing."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} is not here: the shared specs and ontologies sit beside the project")
    return path


def load_json(*parts: str):
    return json.loads(shared_path(*parts).read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def engine():
    return backend.engine(DEFAULT_ONTOLOGY)


@pytest.fixture(scope="session")
def kb(engine):
    return engine.kb


@pytest.fixture
def app(tmp_path):
    return create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance")})


@pytest.fixture
def client(app):
    return app.test_client()


@pytest.fixture(scope="session")
def openapi():
    from backend.web.openapi import openapi_document

    return openapi_document()


@pytest.fixture(scope="session")
def validate(openapi):
    """validate(instance, "SchemaName") against the OpenAPI document's component schema."""
    from jsonschema import Draft202012Validator

    def check(instance, name: str) -> None:
        schema = {**openapi, "$ref": f"#/components/schemas/{name}"}
        Draft202012Validator(schema).validate(instance)

    return check
