"""The class tree, the breadcrumbs and the URL in headless Chromium, used as a person would."""

from __future__ import annotations

import json
import math
from pathlib import Path
from urllib.parse import parse_qs, quote, urlparse

from playwright.sync_api import expect

from chromium import screenshot

MIX = "http://www.ease-crc.org/ont/mixing#"
K = "http://example.org/shelf#"
READY = "[data-testid=graph][data-state=ready]"
AXE = Path(__file__).resolve().parent.parent / "node_modules" / "axe-core" / "axe.min.js"

# utensil ─┬─ ladle ── soup ladle
#          └─ spatula
# tool ──── spatula (its second parent), turner
# soup (no sub- or superclass)
SHELF = b"""@prefix : <http://example.org/shelf#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
<http://example.org/shelf> a owl:Ontology .
:Utensil a owl:Class ; rdfs:label "utensil" .
:Ladle a owl:Class ; rdfs:label "ladle" ; rdfs:subClassOf :Utensil .
:SoupLadle a owl:Class ; rdfs:label "soup ladle" ; rdfs:subClassOf :Ladle .
:Spatula a owl:Class ; rdfs:label "spatula" ; rdfs:subClassOf :Utensil, :Tool .
:Tool a owl:Class ; rdfs:label "tool" .
:Turner a owl:Class ; rdfs:label "turner" ; rdfs:subClassOf :Tool .
:Soup a owl:Class ; rdfs:label "soup" .
"""


def upload(page, name: str, data: bytes) -> dict:
    """Choose a file in the page's file input; the API's answer to the upload."""
    with page.expect_response(lambda r: r.url.endswith("/api/ontologies") and r.request.method == "POST") as answer:
        page.get_by_test_id("upload").set_input_files({"name": name, "mimeType": "text/turtle", "buffer": data})
    return answer.value.json()


def drawn(page, ontology_id: str) -> None:
    """Wait until the page shows the ontology's graph and its tree."""
    page.wait_for_function(
        """id => document.querySelector('[data-testid=ontology-select]').value === id
                 && document.querySelector('[data-testid=graph]').dataset.state === 'ready'
                 && document.querySelector('[data-testid=progress]').hidden
                 && document.querySelector('[data-testid=class-tree]').dataset.state === 'ready'""",
        arg=ontology_id,
    )


def shelf(page) -> str:
    page.goto("/")
    page.wait_for_selector(READY, state="attached")
    record = upload(page, "shelf.ttl", SHELF)
    drawn(page, record["id"])
    return record["id"]


def rows(page):
    return page.get_by_test_id("class-tree").get_by_test_id("tree-item")


def row(page, iri: str, level: int | None = None):
    where = f"[data-iri='{iri}']" + (f"[aria-level='{level}']" if level else "")
    return page.get_by_test_id("class-tree").locator(f"[data-testid=tree-item]{where}")


def focus_of(page) -> tuple[str | None, str | None]:
    query = parse_qs(urlparse(page.url).query)
    return query.get("ontology", [None])[0], query.get("focus", [None])[0]


def axe(page, include: list[str]) -> dict:
    """axe-core's WCAG 2 A and AA violations inside the given parts of the page, and the rules that passed."""
    # as the devtools do: the page's Content-Security-Policy refuses inline scripts
    page.evaluate(AXE.read_text(encoding="utf-8") + "\n;0")
    return page.evaluate(
        """async (include) => {
             const tags = ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa'];
             const context = { include: include.map((s) => [s]) };
             const result = await axe.run(context, { runOnly: { type: 'tag', values: tags } });
             return { violations: result.violations.map((v) => ({ id: v.id, impact: v.impact,
                                                                   nodes: v.nodes.map((n) => n.target) })),
                      passes: result.passes.map((p) => p.id) };
           }""",
        include,
    )


def test_the_tree_shows_the_top_classes_with_their_counts(page):
    shelf(page)
    tops = rows(page)
    expect(tops).to_have_count(3)
    expect(tops).to_have_text(["soup", "tool2", "utensil3"])  # label then descendants: none shown for 0
    expect(tops.nth(2)).to_have_attribute("aria-expanded", "false")
    expect(tops.nth(0)).not_to_have_attribute("aria-expanded", "true")
    assert tops.nth(0).get_attribute("aria-expanded") is None, "a class without subclasses has nothing to expand"
    expect(tops.nth(2)).to_have_attribute("aria-setsize", "3")
    expect(tops.nth(2)).to_have_attribute("aria-posinset", "3")
    expect(tops.nth(2)).to_have_attribute("aria-level", "1")


def test_expanding_a_class_loads_its_children(page):
    shelf(page)
    utensil = row(page, K + "Utensil")
    utensil.locator(".tree-toggle").click()
    expect(utensil).to_have_attribute("aria-expanded", "true")
    expect(rows(page)).to_have_text(["soup", "tool2", "utensil3", "ladle1", "spatula"])
    expect(row(page, K + "Ladle")).to_have_attribute("aria-level", "2")
    utensil.locator(".tree-toggle").click()
    expect(rows(page)).to_have_count(3)


def test_clicking_a_row_focuses_the_class_in_the_graph_the_details_and_the_breadcrumbs(page):
    page.goto("/")
    page.wait_for_selector(READY, state="attached")
    page.wait_for_selector("[data-testid=class-tree][data-state=ready]", state="attached")
    row(page, f"{MIX}Ingredient").locator(".tree-toggle").click()
    row(page, f"{MIX}WetIngredient").click()
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("wet ingredient")
    page.wait_for_function(f"window.graphView.focused === '{MIX}WetIngredient'")
    assert f"{MIX}WetIngredient" in page.evaluate("window.graphView.network.getSelectedNodes()")
    expect(row(page, f"{MIX}WetIngredient")).to_have_attribute("aria-selected", "true")
    crumbs = page.get_by_test_id("breadcrumbs")
    expect(crumbs).to_have_text("ingredientwet ingredient")  # the separators are drawn by the style sheet
    crumbs.get_by_role("link", name="ingredient").click()  # a crumb focuses its class
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("ingredient")
    expect(row(page, f"{MIX}Ingredient")).to_have_attribute("aria-selected", "true")


def test_a_search_reveals_the_class_in_the_tree(page):
    shelf(page)
    page.get_by_test_id("search-input").fill("soup ladle")
    expect(page.get_by_test_id("search-suggestions").get_by_role("option").first).to_contain_text("soup ladle")
    page.get_by_test_id("search-input").press("Enter")
    found = row(page, K + "SoupLadle")
    expect(found).to_have_attribute("aria-selected", "true")
    expect(found).to_be_in_viewport()
    expect(found).to_have_attribute("aria-level", "3")
    expect(row(page, K + "Ladle")).to_have_attribute("aria-expanded", "true")
    expect(row(page, K + "Utensil")).to_have_attribute("aria-expanded", "true")
    expect(page.get_by_test_id("breadcrumbs")).to_have_text("utensilladlesoup ladle")
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("soup ladle")


def test_a_class_with_two_parents_shows_under_both(page):
    shelf(page)
    for parent in ("Utensil", "Tool"):
        row(page, K + parent).locator(".tree-toggle").click()
    spatulas = page.get_by_test_id("class-tree").locator(f"[data-iri='{K}Spatula']")
    expect(spatulas).to_have_count(2)
    marker = spatulas.first.get_by_test_id("tree-multi")
    expect(marker).to_have_attribute("title", "also under 1 other class")
    marker.hover()  # the marker then names the other parent
    expect(spatulas.nth(0).get_by_test_id("tree-multi")).to_have_attribute("title", "also under utensil")
    spatulas.nth(1).get_by_test_id("tree-multi").hover()
    expect(spatulas.nth(1).get_by_test_id("tree-multi")).to_have_attribute("title", "also under tool")
    expect(row(page, K + "Turner").get_by_test_id("tree-multi")).to_have_count(0)
    screenshot(page, "tree-two-parents")


def test_the_tree_works_from_the_keyboard_alone(page):
    shelf(page)
    page.get_by_test_id("tree-toggle").focus()
    page.keyboard.press("Tab")  # into the tree: its one tab stop, the first row
    active = page.locator(":focus")
    expect(active).to_have_attribute("data-iri", K + "Soup")
    page.keyboard.press("End")
    expect(active).to_have_attribute("data-iri", K + "Utensil")
    page.keyboard.press("ArrowRight")  # expands
    expect(row(page, K + "Utensil")).to_have_attribute("aria-expanded", "true")
    page.keyboard.press("ArrowRight")  # to the first child
    expect(page.locator(":focus")).to_have_attribute("data-iri", K + "Ladle")
    page.keyboard.press("ArrowDown")
    expect(page.locator(":focus")).to_have_attribute("data-iri", K + "Spatula")
    page.keyboard.press("Enter")
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("spatula")
    assert focus_of(page)[1] == K + "Spatula"
    page.keyboard.press("ArrowUp")
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")
    expect(page.locator(":focus")).to_have_attribute("data-iri", K + "SoupLadle")
    page.keyboard.press("ArrowLeft")  # a leaf: to its parent
    expect(page.locator(":focus")).to_have_attribute("data-iri", K + "Ladle")
    page.keyboard.press("ArrowLeft")  # expanded: collapses
    expect(row(page, K + "Ladle")).to_have_attribute("aria-expanded", "false")
    page.keyboard.press("Home")
    expect(page.locator(":focus")).to_have_attribute("data-iri", K + "Soup")
    assert page.locator("[data-testid=class-tree] [tabindex='0']").count() == 1, "one tab stop"
    page.keyboard.press("Shift+Tab")
    expect(page.get_by_test_id("tree-toggle")).to_be_focused()


def test_the_url_holds_ontology_and_focus_and_back_and_forward_go_through_the_focus(page):
    oid = shelf(page)
    assert focus_of(page) == (oid, None)
    row(page, K + "Soup").click()
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("soup")
    assert focus_of(page) == (oid, K + "Soup")
    row(page, K + "Tool").click()
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("tool")
    assert focus_of(page) == (oid, K + "Tool")
    page.go_back()
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("soup")
    expect(row(page, K + "Soup")).to_have_attribute("aria-selected", "true")
    assert focus_of(page) == (oid, K + "Soup")
    page.go_forward()
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("tool")
    expect(row(page, K + "Tool")).to_have_attribute("aria-selected", "true")
    # switching the ontology clears the focus; back returns to it
    page.get_by_test_id("ontology-select").select_option("mixing")
    drawn(page, "mixing")
    assert focus_of(page) == ("mixing", None)
    expect(page.get_by_test_id("breadcrumbs").get_by_role("link")).to_have_count(0)
    expect(page.get_by_test_id("node-details")).to_have_count(0)
    expect(row(page, f"{MIX}Ingredient")).to_be_visible()
    page.go_back()
    drawn(page, oid)
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("tool")
    expect(row(page, K + "Tool")).to_have_attribute("aria-selected", "true")


def test_a_link_with_a_focus_opens_that_class(page):
    oid = shelf(page)
    page.goto(f"/?ontology={oid}&focus={quote(K + 'SoupLadle', safe='')}")
    drawn(page, oid)
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("soup ladle")
    expect(row(page, K + "SoupLadle")).to_have_attribute("aria-selected", "true")
    expect(page.get_by_test_id("breadcrumbs").get_by_role("link", name="ladle")).to_have_attribute(
        "href", f"/?ontology={oid}&focus={quote(K + 'Ladle', safe='')}")
    page.goto(f"/?ontology=mixing&focus={quote(MIX + 'Whisk', safe='')}")
    drawn(page, "mixing")
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text("whisk")
    page.wait_for_function(f"window.graphView.focused === '{MIX}Whisk'")
    screenshot(page, "tree-link-whisk")


# the tree's rows wholly inside its box, top to bottom
VISIBLE = """[...document.querySelectorAll('[data-testid=class-tree] [role=treeitem]')].filter((r) => {
  const box = document.querySelector('[data-testid=class-tree]').getBoundingClientRect(), b = r.getBoundingClientRect();
  return b.top >= box.top - 0.5 && b.bottom <= box.bottom + 0.5; }).sort((a, b) => a.offsetTop - b.offsetTop)"""


def big_shelf(children: int) -> bytes:
    lines = ["@prefix : <http://example.org/big#> .", "@prefix owl: <http://www.w3.org/2002/07/owl#> .",
             "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .", ':Root a owl:Class ; rdfs:label "root" .']
    lines += [f':C{i:05d} rdfs:subClassOf :Root ; rdfs:label "class {i:05d}" .' for i in range(children)]
    lines.append(":C00007 rdfs:subClassOf :C00003 .")
    return "\n".join(lines).encode()


def test_a_class_with_twenty_thousand_children_keeps_few_rows_in_the_dom(page):
    page.goto("/")
    page.wait_for_selector(READY, state="attached")
    record = upload(page, "big.ttl", big_shelf(20_000))
    # the tree of the new ontology; the graph of 20,000 classes may still be on its way
    page.wait_for_function("""id => document.querySelector('[data-testid=ontology-select]').value === id
                              && document.querySelector('[data-testid=class-tree]').dataset.state === 'ready'""",
                           arg=record["id"])
    root = row(page, "http://example.org/big#Root")
    expect(root).to_contain_text("20000")  # every class below it
    root.locator(".tree-toggle").click()
    first = row(page, "http://example.org/big#C00000")
    expect(first).to_have_attribute("aria-setsize", "20000")
    tree = page.get_by_test_id("class-tree")
    in_dom = page.locator("[data-testid=class-tree] [role=treeitem]")
    assert in_dom.count() < 80
    # to the middle and to the end: the rows there are read and drawn, and the DOM stays small
    for fraction in (0.5, 1.0):
        top = tree.evaluate(
            "(el, f) => { el.scrollTop = f * (el.scrollHeight - el.clientHeight); return el.scrollTop; }", fraction)
        page.wait_for_function(
            """() => { const shown = visibleRows(); return shown.length > 5 && shown.every((r) => r.dataset.iri); }"""
            .replace("visibleRows()", VISIBLE))
        labels = page.evaluate(f"{VISIBLE}.map((r) => r.querySelector('.tree-label').textContent)")
        # row 0 is the root, row i its child C(i-1): the labels sort as the numbers do
        # the first row wholly in view (with the half-pixel leeway of VISIBLE), less the root's
        first = math.ceil((top - 0.5) / 26) - 1
        assert labels == [f"class {i:05d}" for i in range(first, first + len(labels))]
        assert in_dom.count() < 80
    assert labels[-1] == "class 19999"
    expect(row(page, "http://example.org/big#C19999")).to_have_attribute("aria-posinset", "20000")
    screenshot(page, "tree-big")


def test_axe_finds_no_violation_in_the_tree_and_the_breadcrumbs(page):
    shelf(page)
    row(page, K + "Utensil").locator(".tree-toggle").click()
    row(page, K + "Spatula").click()
    expect(page.get_by_test_id("breadcrumbs-more")).to_be_visible()
    page.get_by_test_id("breadcrumbs-more").click()  # the second path: under utensil
    expect(page.get_by_test_id("breadcrumbs").get_by_role("link", name="utensil")).to_be_visible()
    checked = axe(page, ["#tree-panel", "#breadcrumbs"])
    assert checked["violations"] == [], json.dumps(checked["violations"], indent=1)
    # the rules of the tree pattern did look at it
    assert {"aria-required-children", "aria-required-parent", "aria-allowed-attr", "color-contrast"} <= set(
        checked["passes"])
    page.set_viewport_size({"width": 600, "height": 900})
    expect(row(page, K + "Spatula")).to_be_visible()
    assert axe(page, ["#tree-panel", "#breadcrumbs"])["violations"] == []
    screenshot(page, "tree-600")


def test_the_tree_folds_away_and_back(page):
    shelf(page)
    toggle = page.get_by_test_id("tree-toggle")
    graph_width = page.get_by_test_id("graph").bounding_box()["width"]
    toggle.click()
    expect(page.get_by_test_id("class-tree")).to_be_hidden()
    expect(toggle).to_have_attribute("aria-expanded", "false")
    page.wait_for_function("w => document.querySelector('[data-testid=graph]').clientWidth > w + 100", arg=graph_width)
    toggle.click()
    expect(page.get_by_test_id("class-tree")).to_be_visible()
    expect(toggle).to_have_attribute("aria-expanded", "true")
    expect(rows(page)).to_have_count(3)
