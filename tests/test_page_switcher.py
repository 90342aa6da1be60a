"""The ontology switcher in headless Chromium: Load ontology… from the keyboard, deleting an upload, the class count."""

from __future__ import annotations

import re

from playwright.sync_api import expect

from chromium import screenshot
from conftest import data_path

READY = "[data-testid=graph][data-state=ready]"
KITCHEN = b"""@prefix : <http://example.org/kitchen#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
:Utensil a owl:Class ; rdfs:label "utensil" .
:Ladle a owl:Class ; rdfs:label "ladle" ; rdfs:subClassOf :Utensil .
"""


def open_graph(page):
    page.goto("/")
    page.wait_for_selector(READY)


def upload(page, name: str, data: bytes) -> dict:
    """Choose a file in the page's file input; the API's answer to the upload."""
    with page.expect_response(lambda r: r.url.endswith("/api/ontologies") and r.request.method == "POST") as answer:
        page.get_by_test_id("upload").set_input_files(
            {"name": name, "mimeType": "application/octet-stream", "buffer": data})
    return answer.value.json()


def drawn(page, ontology_id: str) -> None:
    """Wait until the page shows the given ontology's graph and has finished loading it."""
    page.wait_for_function(
        """id => document.querySelector('[data-testid=ontology-select]').value === id
                 && document.querySelector('[data-testid=graph]').dataset.state === 'ready'
                 && document.querySelector('[data-testid=progress]').hidden""",
        arg=ontology_id,
    )


def tab_to(page, pattern: str, presses: int = 20) -> bool:
    """Press Tab from the top of the page until the focused element's text matches; whether it did."""
    for _ in range(presses):
        page.keyboard.press("Tab")
        text = page.evaluate("() => document.activeElement ? document.activeElement.textContent.trim() : ''")
        if re.search(pattern, text):
            return True
    return False


def test_the_keyboard_reaches_load_ontology_and_enter_opens_the_file_chooser(page):
    # Playwright turns on the interception of file choosers when the first listener is added, and without
    # waiting: a chooser opened at once after expect_file_chooser() may slip past it, so turn it on first
    page.on("filechooser", lambda chooser: None)
    open_graph(page)
    assert tab_to(page, r"^Load ontology"), "Tab never reached Load ontology…"
    focused = page.evaluate("() => [document.activeElement.tagName, document.activeElement.dataset.testid]")
    assert focused == ["BUTTON", "upload-button"]
    with page.expect_file_chooser() as chooser:
        page.keyboard.press("Enter")
    with page.expect_response(lambda r: r.url.endswith("/api/ontologies") and r.request.method == "POST") as answer:
        chooser.value.set_files({"name": "kitchen.ttl", "mimeType": "text/turtle", "buffer": KITCHEN})
    record = answer.value.json()
    drawn(page, record["id"])
    expect(page.get_by_test_id("graph-status")).to_contain_text("2 classes")
    with page.expect_file_chooser():  # Space activates it too, as any button
        page.get_by_test_id("upload-button").focus()
        page.keyboard.press(" ")


def test_an_upload_is_deleted_from_the_page_after_a_confirmation(page):
    open_graph(page)
    delete = page.get_by_test_id("ontology-delete")
    expect(delete).to_be_hidden()  # the bundled ontology cannot be deleted
    record = upload(page, "kitchen.ttl", KITCHEN)
    drawn(page, record["id"])
    expect(delete).to_be_visible()
    expect(delete).to_have_accessible_name(re.compile("kitchen.ttl"))
    screenshot(page, "switcher-delete")
    messages = []

    def dismiss(dialog):
        messages.append(dialog.message)
        dialog.dismiss()

    page.once("dialog", dismiss)
    delete.click()
    assert messages and "kitchen.ttl" in messages[0]
    assert page.request.get(f"/api/ontologies/{record['id']}").ok, "dismissing the question deleted it"
    expect(page.get_by_test_id("ontology-select")).to_have_value(record["id"])

    page.once("dialog", lambda dialog: dialog.accept())
    with page.expect_response(lambda r: r.request.method == "DELETE") as deleted:
        delete.click()
    assert deleted.value.status == 204
    drawn(page, "mixing")
    expect(page.get_by_test_id("ontology-select").locator("option")).to_have_count(1)
    expect(delete).to_be_hidden()
    expect(page.get_by_test_id("graph-status")).to_contain_text("67 classes")
    expect(page.get_by_test_id("error")).to_be_hidden()
    assert page.request.get(f"/api/ontologies/{record['id']}").status == 404


def test_the_select_and_the_status_line_give_the_same_class_count(page):
    open_graph(page)
    count = re.compile(r"\((\d+) classes\)")
    status = re.compile(r"(\d+) classes")
    record = upload(page, "foodon_siren.owl", data_path("ontologies", "foodon_siren.owl").read_bytes())
    drawn(page, record["id"])
    for ontology_id in ("mixing", record["id"]):
        page.get_by_test_id("ontology-select").select_option(ontology_id)
        drawn(page, ontology_id)
        option = page.get_by_test_id("ontology-select").locator("option:checked").inner_text()
        shown = page.get_by_test_id("graph-status").inner_text()
        assert count.search(option)[1] == status.search(shown)[1], f"select says {option!r}, status says {shown!r}"
