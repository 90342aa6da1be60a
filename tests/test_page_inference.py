"""The inference form in headless Chromium: typed fuzzy names, suggestions, plans in words, HermiT."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

from chromium import screenshot

READY = "[data-testid=graph][data-state=ready]"


def open_form(page):
    page.goto("/")
    page.wait_for_selector(READY)
    page.wait_for_selector("[data-testid=infer-form][data-ready=true]", state="attached")
    page.get_by_test_id("tab-infer").click()


def add_ingredient(page, name: str) -> None:
    box = page.get_by_test_id("infer-ingredient")
    box.fill(name)
    box.press("Enter")


def infer(page, task: str, ingredients: list[str], tool: str = "", container: str = "", hermit: bool = False):
    """Fill the form as typed text and submit it; the API's answer (or error) as JSON."""
    open_form(page)
    page.get_by_test_id("infer-task").fill(task)
    for name in ingredients:
        add_ingredient(page, name)
    page.get_by_test_id("infer-tool").fill(tool)
    page.get_by_test_id("infer-container").fill(container)
    page.get_by_test_id("infer-hermit").set_checked(hermit)
    with page.expect_response(lambda r: r.url.endswith("/api/infer")) as answer:
        page.get_by_test_id("infer-submit").click()
    return answer.value.json()


def test_an_infeasible_plan_says_in_words_that_there_is_no_room(page):
    answer = infer(page, "stirring task", ["cow milk", "flour"], "whisk", "pasta bowl")
    radius = answer["motions"][0]["action_radius"]
    assert radius["upper"] < 0  # the case in hand: the whisk is wider than the motion allows
    motions = page.get_by_test_id("infer-motions")
    expect(motions).to_contain_text("no room")
    text = motions.inner_text()
    assert not re.search(r"\d\s*–\s*[-−]", text), f"a range that ends below zero: {text}"
    upper = f"{radius['upper']:g}".replace("-", "−")
    assert f"{upper} m" in text, text  # the number that matters is still given
    fit = page.get_by_test_id("infer-fit")
    expect(fit).to_contain_text("The whisk does not fit the pasta bowl")
    expect(fit).to_contain_text("no room")
    tree = page.get_by_test_id("task-tree").inner_text()
    assert "{" not in tree and "action_radius" not in tree, tree
    screenshot(page, "inference-no-room")


def test_a_plan_without_a_tool_names_the_tools_that_fit_in_words(page):
    answer = infer(page, "stir", ["milk"], container="pot")
    assert answer["tool"] is None
    fitting = answer["task_tree"][0]["parameters"]["tools_that_fit"]
    assert fitting
    shown = page.get_by_test_id("infer-tools-fit")
    expect(shown).to_contain_text("No tool was named. These tools fit:")
    for tool in fitting:
        expect(shown).to_contain_text(tool)
    tree = page.get_by_test_id("task-tree").inner_text()
    for raw in ("null", "tools_that_fit", "[", "{", '"'):
        assert raw not in tree, f"{raw!r} in the task tree: {tree}"
    expect(page.get_by_test_id("task-tree")).to_contain_text("these fit: " + ", ".join(fitting))


def test_the_answer_says_whether_hermit_checked_it(page):
    answer = infer(page, "beat", ["eggs"], "fork", "small bowl", hermit=True)
    assert answer["reasoner"] == "hermit"
    reasoner = page.get_by_test_id("infer-reasoner")
    expect(reasoner).to_contain_text("Checked with the HermiT reasoner")
    expect(reasoner).to_contain_text(answer["motion"]["label"])
    screenshot(page, "inference-hermit")
    answer = infer(page, "beat", ["eggs"], "fork", "small bowl")
    assert answer["reasoner"] == "fast"
    expect(page.get_by_test_id("infer-reasoner")).not_to_contain_text("Checked with the HermiT reasoner")
    expect(page.get_by_test_id("infer-reasoner")).to_contain_text("fast path")


def test_typed_fuzzy_names_are_accepted(page):
    answer = infer(page, "beat", ["eggs"], "fork", "small bowl")
    assert answer["container"]["label"] == "pasta bowl" and answer["ingredients"][0]["label"] == "egg"
    expect(page.get_by_test_id("infer-ingredient-chip")).to_have_text(["eggs×"])
    result = page.get_by_test_id("infer-result")
    expect(result).to_contain_text("beating task with egg (semi-liquid)")
    expect(page.get_by_test_id("infer-fit")).to_contain_text("The fork fits the pasta bowl.")


@pytest.mark.http_errors(422)
def test_the_suggestions_for_an_unknown_name_can_be_clicked(page):
    answer = infer(page, "stir", ["milx", "flour"], "whisk", "pot")
    assert answer["error"]["code"] == "unknown_name"
    suggested = [s["label"] for s in answer["error"]["suggestions"]]
    buttons = page.get_by_test_id("infer-suggestion")
    expect(buttons).to_have_text(suggested)
    screenshot(page, "inference-suggestions")
    with page.expect_response(lambda r: r.url.endswith("/api/infer")) as again:
        buttons.filter(has_text="cow milk").click()
    assert again.value.ok
    assert again.value.request.post_data_json["ingredients"] == ["cow milk", "flour"]
    expect(page.get_by_test_id("infer-ingredient-chip")).to_have_text(["cow milk×", "flour×"])
    expect(page.get_by_test_id("task-tree")).to_be_visible()
    expect(page.get_by_test_id("infer-error")).to_have_count(0)


def test_ingredients_are_added_and_removed_without_ctrl_click(page):
    open_form(page)
    vocabulary = page.request.get("/api/vocabulary").json()
    options = page.locator("#infer-ingredient-list option")
    expect(options).to_have_count(len(vocabulary["ingredients"]))  # every entry can still be picked from the list
    box = page.get_by_test_id("infer-ingredient")
    box.press_sequentially("milk, flour,", delay=10)  # a comma adds what was typed
    chips = page.get_by_test_id("infer-ingredient-chip")
    expect(chips).to_have_text(["milk×", "flour×"])
    page.get_by_role("button", name="Remove milk").click()
    expect(chips).to_have_text(["flour×"])
    expect(box).to_be_focused()
    add_ingredient(page, "Flour")  # the same name twice is one ingredient
    expect(chips).to_have_count(1)
