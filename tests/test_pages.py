"""The page and the front-end packages it is served with, from node_modules or with a notice when they are missing."""

from __future__ import annotations

import pytest

from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY

VIS = "/vendor/vis-network/standalone/umd/vis-network.min.js"


@pytest.fixture
def bare_client(tmp_path):
    """A client of an app whose node_modules folder is empty, as before `npm ci`."""
    (tmp_path / "node_modules").mkdir()
    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance"),
                      "NODE_MODULES": str(tmp_path / "node_modules")})
    return app.test_client()


def test_the_page_loads_vis_network_from_node_modules(client):
    page = client.get("/")
    assert page.status_code == 200
    assert VIS in page.text
    assert "npm ci" not in page.text
    script = client.get(VIS)
    assert script.status_code == 200
    assert "javascript" in script.mimetype
    assert b"vis" in script.data[:2000]


def test_only_the_listed_packages_are_served_and_only_from_their_folders(client):
    assert client.get("/vendor/left-pad/index.js").status_code == 404
    assert client.get("/vendor/vis-network/../package.json").status_code == 404
    assert client.get("/vendor/vis-network/%2e%2e/%2e%2e/package.json").status_code == 404


def test_without_node_modules_the_page_says_to_run_npm_ci(bare_client):
    page = bare_client.get("/")
    assert page.status_code == 200
    assert "The page's front-end libraries are not installed." in page.text
    assert "vis-network is missing from node_modules" in page.text
    assert "<code>npm ci</code>" in page.text
    script = bare_client.get(VIS)
    assert script.status_code == 404
    assert "vis-network is not installed: run npm ci in the project folder." in script.text
