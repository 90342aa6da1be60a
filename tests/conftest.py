"""Fixtures: the app and client built by the factory, the knowledge base, the files in tests/data."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mixing_kb
from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"


def data_path(*parts: str) -> Path:
    """A file under tests/data; a missing one is an error, never a skip."""
    path = DATA.joinpath(*parts)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: tests/data/ holds every file the tests read (see tests/data/SOURCES.md)")
    return path


def load_json(*parts: str):
    """The JSON file under tests/data."""
    return json.loads(data_path(*parts).read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def engine():
    return mixing_kb.engine(DEFAULT_ONTOLOGY)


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
    from mixing_kb.web.openapi import openapi_document

    return openapi_document()


@pytest.fixture(scope="session")
def validate(openapi):
    """validate(instance, "SchemaName") against the OpenAPI document's component schema."""
    from jsonschema import Draft202012Validator

    def check(instance, name: str) -> None:
        schema = {**openapi, "$ref": f"#/components/schemas/{name}"}
        Draft202012Validator(schema).validate(instance)

    return check


# ---- the page in headless Chromium (tests/chromium.py)

BENIGN_HTTP = "Failed to load resource: the server responded with a status of "


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "http_errors(*statuses): error statuses a page test provokes on purpose (Chromium logs each one)"
    )


@pytest.fixture(scope="session")
def live_server(tmp_path_factory):
    """The app on a loopback port for the whole session, with an instance folder of its own."""
    from chromium import serve

    instance = tmp_path_factory.mktemp("live") / "instance"
    app = create_app({"ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(instance)})
    with serve(app) as url:
        yield url


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    from chromium import launch

    with sync_playwright() as playwright:
        try:
            chromium = launch(playwright)
        except FileNotFoundError as exc:
            pytest.fail(str(exc), pytrace=False)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser, live_server, request):
    """A new browser context (its own session cookie) on the live server; a JavaScript or console error fails."""
    from playwright.sync_api import expect

    from chromium import HANG_GUARD_MS, VIEWPORT

    marker = request.node.get_closest_marker("http_errors")
    expected = {f"{BENIGN_HTTP}{status} " for status in (marker.args if marker else ())}
    problems: list[str] = []

    def console(message):
        # Chromium logs every 4xx answer as a console error, also the ones the test asks for on purpose
        if message.type == "error" and not any(message.text.startswith(e) for e in expected):
            problems.append(f"console error: {message.text} ({message.location.get('url')})")

    context = browser.new_context(base_url=live_server, viewport=VIEWPORT, accept_downloads=True)
    context.set_default_timeout(HANG_GUARD_MS)
    expect.set_options(timeout=HANG_GUARD_MS)
    tab = context.new_page()
    tab.on("console", console)
    tab.on("pageerror", lambda exc: problems.append(f"page error: {exc}"))
    request.node.browser_problems = problems
    yield tab
    context.close()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    result = yield
    problems = getattr(item, "browser_problems", None)
    if problems is not None:
        tab = item.funcargs.get("page")
        if tab is not None and not tab.is_closed():
            tab.evaluate("0")  # a round trip delivers the console events still on their way
        if problems:
            pytest.fail("The page reported errors:\n" + "\n".join(problems), pytrace=False)
    return result
