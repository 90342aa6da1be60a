"""The search bar in headless Chromium: kinds, keyboard choice, property hits."""

from __future__ import annotations

from playwright.sync_api import expect

from chromium import screenshot

MIX = "http://www.ease-crc.org/ont/mixing#"
READY = "[data-testid=graph][data-state=ready]"


def suggest(page, text: str):
    page.goto("/")
    page.wait_for_selector(READY)
    box = page.get_by_test_id("search-input")
    box.press_sequentially(text, delay=40)
    options = page.get_by_test_id("search-suggestions").get_by_role("option")
    expect(options.first).to_be_visible()
    return box, options


def test_arrow_down_then_enter_picks_the_first_hit(page):
    box, options = suggest(page, "whisk")
    expect(options.first).to_contain_text("whisk")
    expect(page.locator("#search-suggestions [aria-selected=true]")).to_have_count(0)
    box.press("ArrowDown")
    expect(options.nth(0)).to_have_attribute("aria-selected", "true")
    box.press("Enter")
    page.wait_for_function("id => window.graphView.focused === id", arg=f"{MIX}Whisk")
    expect(box).to_have_value("whisk")


def test_enter_without_a_highlight_picks_the_first_hit(page):
    box, options = suggest(page, "whisk")
    expect(options.first).to_contain_text("whisk")
    box.press("Enter")
    page.wait_for_function("id => window.graphView.focused === id", arg=f"{MIX}Whisk")


def test_hits_show_their_kind_and_a_property_opens_its_details(page):
    box, options = suggest(page, "has")
    expect(box).to_have_attribute("placeholder", "Search classes, properties, individuals…")
    first = options.first
    expect(first.get_by_test_id("hit-kind")).to_have_text("property")
    kinds = options.evaluate_all("lis => lis.map(li => li.querySelector('[data-testid=hit-kind]').textContent)")
    assert "class" in kinds
    screenshot(page, "search-kinds")
    box.press("ArrowDown")
    box.press("Enter")
    details = page.locator("[data-testid=node-details][data-kind=property]")
    expect(details).to_be_visible()
    expect(details.locator("h2")).to_have_text("has motion")
    expect(page.get_by_test_id("property-domain")).to_have_text("motion")
    expect(page.get_by_test_id("node-used-in")).to_contain_text("hasMotion some")
