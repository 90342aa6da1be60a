"""The query builder in headless Chromium: Start over, and SPARQL parse errors in words."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

READY = "[data-testid=graph][data-state=ready]"


def open_query_builder(page):
    page.goto("/")
    page.wait_for_selector(READY)
    page.get_by_test_id("query-builder").click()


def subjects(page) -> int:
    """How many subjects the select offers, its placeholder left out."""
    return page.get_by_test_id("qb-subject").locator("option").count() - 1


def test_start_over_clears_the_filter_and_lists_every_subject_again(page):
    open_query_builder(page)
    subject = page.get_by_test_id("qb-subject").locator("option")
    page.wait_for_function("() => document.querySelector('[data-testid=qb-subject]').options.length > 10")
    everything = subjects(page)
    page.get_by_test_id("qb-subject-filter").press_sequentially("hand mix", delay=20)
    expect(subject).to_have_count(2)  # the placeholder and the one match
    page.get_by_test_id("qb-subject").select_option(label="hand mixer")
    page.get_by_test_id("qb-predicate").select_option("subClassOf")
    page.get_by_test_id("qb-add").click()
    expect(page.get_by_test_id("qb-triples").locator(".chip")).to_have_count(1)
    page.get_by_test_id("qb-clear").click()
    expect(page.get_by_test_id("qb-subject-filter")).to_have_value("")
    expect(page.get_by_test_id("qb-triples").locator(".chip")).to_have_count(0)
    expect(subject).to_have_count(everything + 1)


@pytest.mark.http_errors(400)
def test_a_sparql_parse_error_is_a_short_sentence(page):
    open_query_builder(page)
    page.get_by_test_id("qb-subject-filter").press_sequentially("hand mix", delay=20)
    expect(page.get_by_test_id("qb-subject").locator("option")).to_have_count(2)
    page.get_by_test_id("qb-subject").select_option(label="hand mixer")
    page.get_by_test_id("qb-predicate").select_option("subClassOf")
    page.get_by_test_id("qb-add").click()
    sparql = page.get_by_test_id("sparql")
    expect(sparql).to_be_visible()
    sparql.fill("ASK {\n  ?s ?p ?o")  # the group is never closed
    page.get_by_test_id("qb-run").click()
    error = page.get_by_test_id("qb-result").locator(".refusal")
    expect(error).to_contain_text("line 2, column")
    text = error.inner_text()
    assert len(text) < 200, text
    assert "..=" not in text and "\\u{" not in text and "[_]" not in text, text  # no grammar of Unicode ranges
    assert re.search(r'expected .*"\}"', text), text
