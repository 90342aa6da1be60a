"""The details panel in headless Chromium: Manchester text, "used in" links, expression nodes, switching
ontologies, and no WCAG 2 A/AA violation found by axe-core."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import expect

from chromium import HANG_GUARD_MS, VIEWPORT, screenshot

MIX = "http://www.ease-crc.org/ont/mixing#"
READY = "[data-testid=graph][data-state=ready]"
AXE = Path(__file__).resolve().parent.parent / "node_modules" / "axe-core" / "axe.min.js"
KITCHEN = b"""@prefix : <http://example.org/kitchen-details#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
<http://example.org/kitchen-details> a owl:Ontology .
:Utensil a owl:Class ; rdfs:label "utensil" .
:Ladle a owl:Class ; rdfs:label "ladle" ; rdfs:subClassOf :Utensil .
"""


@pytest.fixture
def axe_page(browser, live_server):
    """A page on which axe-core can be injected: the app's Content-Security-Policy allows no inline script."""
    context = browser.new_context(base_url=live_server, viewport=VIEWPORT, bypass_csp=True)
    context.set_default_timeout(HANG_GUARD_MS)
    errors: list[str] = []
    tab = context.new_page()
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    yield tab
    context.close()
    assert not errors


def open_graph(page):
    page.goto("/")
    page.wait_for_selector(READY)


def show(page, node_id: str, heading: str):
    """Focus a node as the graph does when it is clicked; the details panel, once it shows that node."""
    page.evaluate("id => window.graphView.focus(id)", node_id)
    details = page.get_by_test_id("node-details")
    expect(details.locator("h2")).to_have_text(heading)
    return details


def test_details_show_manchester_text_and_used_in_links_that_focus_their_class(page):
    open_graph(page)
    details = show(page, f"{MIX}WhirlstormMotion", "whirlstorm motion")
    expect(page.get_by_test_id("node-iri")).to_have_text(f"{MIX}WhirlstormMotion")
    expect(page.get_by_test_id("node-parents")).to_have_text("mixing motion")
    expect(page.get_by_test_id("node-restrictions")).to_contain_text("radius_upper_bound_relative value 0.7")
    used = page.get_by_test_id("node-used-in")
    expect(used).to_contain_text(
        "'whirlstorm then horizontal' EquivalentTo motion and (hasMotion some ('whirlstorm motion' and "
        "(followedBy some 'horizontal elliptical motion') and (followedBy exactly 1 motion)))")
    expect(details.get_by_test_id("node-annotations")).to_contain_text("A spiral from the upper action radius")
    screenshot(page, "details-manchester")
    used.get_by_role("link", name="whirlstorm then horizontal").click()
    target = f"{MIX}WhirlstormThenHorizontal"
    page.wait_for_function("id => window.graphView.focused === id", arg=target)
    expect(page.locator(f"[data-testid=node-details][data-id='{target}'] h2")).to_have_text(
        "whirlstorm then horizontal")


def test_an_expression_node_shows_its_text_and_its_owner(page):
    open_graph(page)
    show(page, f"{MIX}WhirlstormThenHorizontal", "whirlstorm then horizontal")
    equivalent = page.get_by_test_id("node-equivalent")
    expect(equivalent).to_contain_text("motion and (hasMotion some ('whirlstorm motion' and")
    equivalent.get_by_role("link", name="show in graph").click()
    expression = page.locator("[data-testid=node-details][data-kind=expression]")
    expect(expression).to_be_visible()
    expect(page.get_by_test_id("node-manchester")).to_have_text(
        "motion and (hasMotion some ('whirlstorm motion' and (followedBy some 'horizontal elliptical motion') "
        "and (followedBy exactly 1 motion)))")
    focused = page.evaluate("window.graphView.focused")
    assert focused.startswith("x:") and expression.get_attribute("data-id") == focused
    owner = page.get_by_test_id("node-owner")
    expect(owner).to_have_text("Part of whirlstorm then horizontal")
    screenshot(page, "details-expression")
    owner.get_by_role("link").click()
    page.wait_for_function("id => window.graphView.focused === id", arg=f"{MIX}WhirlstormThenHorizontal")


def test_restriction_values_appear_once(page):
    open_graph(page)
    show(page, f"{MIX}Whisk", "whisk")
    restrictions = page.get_by_test_id("node-restrictions")
    expect(restrictions).to_contain_text("default_dimension_x value 0.11")
    text = page.get_by_test_id("details").inner_text()
    assert text.count("0.11") == 1, text


def test_switching_the_ontology_clears_the_old_details(page):
    open_graph(page)
    show(page, f"{MIX}Whisk", "whisk")
    with page.expect_response(lambda r: r.url.endswith("/api/ontologies") and r.request.method == "POST"):
        page.get_by_test_id("upload").set_input_files(
            {"name": "kitchen-details.ttl", "mimeType": "text/turtle", "buffer": KITCHEN})
    page.wait_for_function("""() => document.querySelector('[data-testid=ontology-select]').value !== 'mixing'
        && document.querySelector('[data-testid=graph]').dataset.state === 'ready'""")
    expect(page.get_by_test_id("node-details")).to_have_count(0)
    expect(page.get_by_test_id("details-hint")).to_be_visible()
    # the new ontology's classes show their details
    show(page, "http://example.org/kitchen-details#Ladle", "ladle")
    expect(page.get_by_test_id("node-parents")).to_have_text("utensil")


@pytest.mark.parametrize("width", [1400, 600])
def test_axe_finds_no_wcag_violation_on_the_details_panel(axe_page, width):
    page = axe_page
    page.set_viewport_size({"width": width, "height": 900})
    open_graph(page)
    show(page, f"{MIX}WhirlstormMotion", "whirlstorm motion")
    page.add_script_tag(path=str(AXE))
    result = page.evaluate("""() => axe.run(document.querySelector('[data-tab-body=details]'),
        { runOnly: { type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa'] } })""")
    assert [(v["id"], [n["target"] for n in v["nodes"]]) for v in result["violations"]] == []
    assert result["passes"], "axe checked nothing"
    screenshot(page, f"details-axe-{width}")
    # the links are reachable by keyboard and are real links
    hrefs = page.locator("[data-testid=node-details] a").evaluate_all("as => as.map(a => a.getAttribute('href'))")
    assert hrefs and all(h and h != "#" for h in hrefs)
