"""A person's path through a big real ontology in headless Chromium: search, tree, neighbourhood, expand and
collapse, edge filter, a "used in" link and Back; once with the mouse, once with the keyboard alone.

The ontology is FoodOn's SIREN subset (tests/data/ontologies/foodon_siren.owl, 1,021 classes); every
expected class is read from the file itself.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pyoxigraph as ox
from playwright.sync_api import expect

from chromium import screenshot

ROOT = Path(__file__).resolve().parents[1]
FILE = ROOT / "tests" / "data" / "ontologies" / "foodon_siren.owl"
OBO = "http://purl.obolibrary.org/obo/"
TARGET = f"{OBO}FOODON_03470123"  # "sterilization by heating": one parent, two children, named in others' axioms
READY = "[data-testid=graph][data-state=ready]"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
OWL = "http://www.w3.org/2002/07/owl#"


def _store() -> ox.Store:
    store = ox.Store()
    store.load(path=str(FILE), format=ox.RdfFormat.RDF_XML)
    return store


def facts() -> dict:
    """The target's label, named parents and children, and the named classes whose axioms mention it."""
    store = _store()
    target = f"<{TARGET}>"

    def column(query: str) -> set[str]:
        return {row[0].value for row in store.query(query)}

    label = next(iter(column(f"SELECT ?l WHERE {{ {target} <{RDFS}label> ?l }}")))
    parents = column(f"SELECT ?p WHERE {{ {target} <{RDFS}subClassOf> ?p FILTER(isIRI(?p)) }}")
    children = column(f"SELECT ?c WHERE {{ ?c <{RDFS}subClassOf> {target} FILTER(isIRI(?c)) }}")
    # a class whose superclass or equivalent expression reaches the target through blank nodes
    users = column(f"""SELECT DISTINCT ?c WHERE {{
        ?c <{RDFS}subClassOf>|<{OWL}equivalentClass> ?x . FILTER(isIRI(?c) && isBlank(?x))
        ?x (!<urn:none>)* ?b . ?b ?p {target} . FILTER(isBlank(?b)) }}""")
    labelled = {}
    for user in users:
        names = column(f"SELECT ?l WHERE {{ <{user}> <{RDFS}label> ?l }}")
        if names:
            labelled[user] = next(iter(names))
    return {"label": label, "parents": parents, "children": children, "users": users, "labelled_users": labelled}


def upload(page) -> str:
    page.goto("/")
    page.wait_for_selector(READY)
    with page.expect_response(lambda r: r.url.endswith("/api/ontologies") and r.request.method == "POST") as answer:
        page.get_by_test_id("upload").set_input_files(str(FILE))
    oid = answer.value.json()["id"]
    page.wait_for_function(
        """id => document.querySelector('[data-testid=ontology-select]').value === id
                 && document.querySelector('[data-testid=graph]').dataset.state === 'ready'
                 && document.querySelector('[data-testid=class-tree]').dataset.state === 'ready'""", arg=oid)
    return oid


def wait_focused(page, iri: str) -> None:
    page.wait_for_function("id => window.graphView.focusedId() === id"
                           " && document.querySelector('[data-testid=graph]').dataset.state === 'ready'", arg=iri)


def on_screen(page, ids) -> dict[str, bool]:
    """Whether each node is drawn inside the graph element's box, from its DOM position."""
    box = page.get_by_test_id("graph").bounding_box()
    points = page.evaluate("""ids => { const n = window.graphView.network, p = n.getPositions(ids);
        return Object.fromEntries(ids.map(id => [id, p[id] ? n.canvasToDOM(p[id]) : null])); }""", sorted(ids))
    return {i: p is not None and 0 <= p["x"] <= box["width"] and 0 <= p["y"] <= box["height"]
            for i, p in points.items()}


def node_point(page, node_id: str) -> tuple[float, float]:
    box = page.get_by_test_id("graph").bounding_box()
    dom = page.evaluate("id => { const n = window.graphView.network; return n.canvasToDOM(n.getPositions([id])[id]); }",
                        node_id)
    return box["x"] + dom["x"], box["y"] + dom["y"]


def neighbours(page, node_id: str) -> set[str]:
    return set(page.evaluate("id => window.graphView.neighbourIds(id)", node_id))


def drawn(page) -> set[str]:
    return set(page.evaluate("window.graphView.data.nodes.map(n => n.id)"))


def focus_in_url(page) -> str | None:
    return parse_qs(urlparse(page.url).query).get("focus", [None])[0]


def tab_to(page, selector: str, presses: int = 120) -> None:
    """Press Tab until the element matching selector has the keyboard focus."""
    for _ in range(presses):
        page.keyboard.press("Tab")
        if page.evaluate("s => document.activeElement && document.activeElement.matches(s)", selector):
            return
    raise AssertionError(f"Tab never reached {selector}")


def check_neighbourhood(page, known: dict) -> None:
    """The focus, its parent and its children are in the view, joined to it and inside the viewport."""
    wait_focused(page, TARGET)
    around = known["parents"] | known["children"]
    assert around <= neighbours(page, TARGET)
    shown = on_screen(page, around | {TARGET})
    assert all(shown.values()), shown
    assert set(page.evaluate("window.graphView.visibleNodeIds()")) >= around | {TARGET}
    expect(page.get_by_test_id("breadcrumbs")).to_contain_text(known["label"])


def test_a_person_explores_with_the_mouse(page):
    known = facts()
    assert len(known["parents"]) == 1 and len(known["children"]) == 2 and known["labelled_users"]
    upload(page)
    # search
    box = page.get_by_test_id("search-input")
    box.press_sequentially(known["label"], delay=20)
    first = page.get_by_test_id("search-suggestions").get_by_role("option").first
    # the hits for the whole name, not those for a part typed before a slow keystroke
    expect(first.locator(".hit-label")).to_have_text(known["label"])
    first.click()
    # the tree opens at the class, the graph shows its neighbourhood, the details its name
    selected = page.locator(f"[data-testid=tree-item][data-iri='{TARGET}']")
    expect(selected).to_have_attribute("aria-selected", "true")
    check_neighbourhood(page, known)
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text(known["label"])
    assert focus_in_url(page) == TARGET
    screenshot(page, "explore-mouse-neighbourhood")
    # expand a child, then collapse it again
    child = sorted(known["children"])[0]
    grandchildren = {row[0].value for row in _store().query(
        f"SELECT ?g WHERE {{ ?g <{RDFS}subClassOf> <{child}> FILTER(isIRI(?g)) }}")}
    before = drawn(page)
    page.mouse.dblclick(*node_point(page, child))
    page.wait_for_function("id => window.graphView.metrics.expand && window.graphView.metrics.expand.id === id",
                           arg=child)
    added = drawn(page) - before
    assert grandchildren <= neighbours(page, child)
    assert added, "expanding a child adds what lies around it"
    page.mouse.click(*node_point(page, child))
    page.get_by_test_id("collapse-node").click()
    page.wait_for_function("ids => ids.every(id => !window.graphView.data.nodes.some(n => n.id === id))",
                           arg=sorted(added))
    assert before <= drawn(page)
    # filter by edge kind: without subclass edges the parent and children are no longer joined to it
    page.get_by_test_id("edge-filter").get_by_label("subclass").uncheck()
    page.wait_for_function("id => window.graphView.current.hidden.edges.size > 0", arg=TARGET)
    assert not (known["parents"] | known["children"]) & neighbours(page, TARGET)
    page.get_by_test_id("edge-filter").get_by_label("subclass").check()
    page.wait_for_function("id => window.graphView.current.hidden.edges.size === 0", arg=TARGET)
    # select the class again (clicking the child showed the child's details), then follow a "used in" link
    page.mouse.click(*node_point(page, TARGET))
    expect(page.locator(f"[data-testid=node-details][data-id='{TARGET}']")).to_be_visible()
    used = page.get_by_test_id("node-used-in")
    user, user_label = sorted(known["labelled_users"].items())[0]
    used.locator(f"a[data-id='{user}']").click()
    wait_focused(page, user)
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text(user_label)
    assert focus_in_url(page) == user
    screenshot(page, "explore-mouse-used-in")
    # Back returns to the class, in the graph, the tree, the details and the address
    page.go_back()
    wait_focused(page, TARGET)
    expect(page.get_by_test_id("node-details").locator("h2")).to_have_text(known["label"])
    expect(selected).to_have_attribute("aria-selected", "true")
    assert focus_in_url(page) == TARGET
    check_neighbourhood(page, known)


def test_a_person_explores_with_the_keyboard_alone(page):
    known = facts()
    upload(page)
    page.locator("body").focus()
    tab_to(page, "[data-testid=search-input]")
    page.keyboard.type(known["label"], delay=20)
    expect(page.get_by_test_id("search-suggestions").get_by_role("option").first.locator(".hit-label")).to_have_text(
        known["label"])
    page.keyboard.press("ArrowDown")
    page.keyboard.press("Enter")
    check_neighbourhood(page, known)
    expect(page.locator(f"[data-testid=tree-item][data-iri='{TARGET}']")).to_have_attribute("aria-selected", "true")
    # into the tree: the selected row holds the tab stop; ArrowRight opens it, ArrowDown reaches a child
    tab_to(page, "[data-testid=tree-item][aria-selected=true]")
    page.keyboard.press("ArrowRight")
    row = page.locator(f"[data-testid=tree-item][data-iri='{TARGET}']")
    expect(row).to_have_attribute("aria-expanded", "true")
    # ArrowDown before the children are drawn would move to the next sibling: wait for them
    page.wait_for_function("ids => ids.some((id) => document.querySelector("
                           "`[data-testid=tree-item][data-iri='${id}']`))", arg=sorted(known["children"]))
    page.keyboard.press("ArrowDown")
    page.wait_for_function("ids => ids.includes(document.activeElement.dataset.iri)", arg=sorted(known["children"]))
    child = page.evaluate("document.activeElement.dataset.iri")
    page.keyboard.press("Enter")
    wait_focused(page, child)
    assert focus_in_url(page) == child
    # two hops from the keyboard show more than one
    one = len(drawn(page))
    page.locator("body").focus()
    tab_to(page, "[data-testid=neighbourhood-hops]")
    page.keyboard.press("ArrowDown")
    page.wait_for_function("n => window.graphView.data.depth === 2 && window.graphView.data.nodes.length > n", arg=one)
    page.keyboard.press("ArrowUp")
    page.wait_for_function("() => window.graphView.data.depth === 1")
    # the edge filter from the keyboard
    tab_to(page, "[data-testid=edge-filter] input[data-kind=subclass]")
    page.keyboard.press("Space")
    page.wait_for_function("id => window.graphView.neighbourIds(id).length === 0"
                           " || !window.graphView.neighbourIds(id).some(n => n === id)", arg=child)
    assert not {TARGET} & neighbours(page, child)
    page.keyboard.press("Space")
    page.wait_for_function("id => window.graphView.current.hidden.edges.size === 0", arg=child)
    # the browser's Back to the class found by the search
    page.go_back()
    check_neighbourhood(page, known)
    # a "used in" link of the class, reached with Tab and followed with Enter
    user = sorted(known["labelled_users"])[0]
    page.locator("body").focus()
    tab_to(page, f"[data-testid=node-used-in] a[data-id='{user}']", presses=400)
    page.keyboard.press("Enter")
    wait_focused(page, user)
    assert focus_in_url(page) == user
    screenshot(page, "explore-keyboard")
