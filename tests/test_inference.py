"""Inference through the HTTP API: every acceptance case, radii, the task tree, the explanation."""

from __future__ import annotations

import pytest

from conftest import load_json
from mixing_kb.core.knowledge import action_radius

CASES = load_json("acceptance", "inference_cases.json")


def _ids(cases):
    return [f"{c['task']}-{'+'.join(c['ingredients'])}-{c['tool']}-{c['container']}".replace(" ", "_") for c in cases]


def _post(client, **body):
    return client.post("/api/infer", json=body)


@pytest.mark.parametrize("case", CASES["cases"], ids=_ids(CASES["cases"]))
def test_acceptance_case(client, validate, case):
    response = _post(client, task=case["task"], ingredients=case["ingredients"], tool=case["tool"],
                     container=case["container"])
    assert response.status_code == 200, response.get_json()
    body = response.get_json()
    validate(body, "InferResponse")
    assert [m["name"] for m in body["motions"]] == [m["motion"] for m in case["expected_motions"]]
    for got, want in zip(body["motions"], case["expected_motions"], strict=True):
        assert got["parameters"] == pytest.approx(want["parameters"])
        assert got["action_radius"] == pytest.approx(want["action_radius"], abs=1e-9)


@pytest.mark.parametrize("case", CASES["solid_cases"], ids=_ids(CASES["solid_cases"]))
def test_solid_case(client, validate, case):
    response = _post(client, task=case["task"], ingredients=case["ingredients"], tool=case["tool"],
                     container=case["container"])
    body = response.get_json()
    if case["expected"] == "no_rule":
        assert response.status_code == 422
        validate(body, "Error")
        assert body["error"]["code"] == "no_rule"
        assert "SolidIngredient" in body["error"]["signature"]
        assert body["error"]["supported"], "a refusal names what is supported"
        assert "solid" in body["error"]["message"]
    else:
        assert response.status_code == 200
        assert [m["name"] for m in body["motions"]] == [case["expected"]]


RADIUS = load_json("acceptance", "radius_cases.json")["cases"]
# A task that yields each motion on its own (docs/knowledge.md, section 4): stir milk → C, mix milk → W.
TASK_FOR = {"CircularMotion": ("stir", ["milk"]), "WhirlstormMotion": ("mix", ["milk"])}


@pytest.mark.parametrize("case", RADIUS, ids=[f"{c['tool']}-{c['container']}-{c['motion']}" for c in RADIUS])
def test_radius_case(client, case):
    task, ingredients = TASK_FOR[case["motion"]]
    body = _post(client, task=task, ingredients=ingredients, tool=case["tool"], container=case["container"]).get_json()
    (motion,) = body["motions"]
    assert motion["name"] == case["motion"]
    assert motion["action_radius"] == pytest.approx({"upper": case["upper"], "lower": case["lower"]}, abs=1e-9)
    assert motion["feasible"] is case["feasible"]
    assert body["feasible"] is case["feasible"]
    if not case["feasible"]:
        (warning,) = body["warnings"]
        assert "does not fit" in warning and f"{case['upper']:g}" in warning


def test_formula_of_the_spec_for_the_whisk_in_a_salad_bowl():
    radius = action_radius((0.25, 0.25, 0.11), (0.11, 0.08, 0.31), 0.7, 0.0)
    assert (radius.upper, radius.lower) == pytest.approx((0.0325, 0.0))
    assert radius.feasible


def test_the_formula_takes_the_larger_horizontal_extents_and_bounds_lower_at_zero():
    # C = 0.37 (the y of the container), T = 0.11 (the x of the tool): upper = (0.37·0.7 − 0.11)/2, lower = max(0, …)
    radius = action_radius((0.31, 0.37, 0.11), (0.11, 0.08, 0.31), 0.7, 0.1)
    assert (radius.upper, radius.lower) == pytest.approx(((0.37 * 0.7 - 0.11) / 2, 0.0))
    tight = action_radius((0.14, 0.14, 0.06), (0.11, 0.08, 0.31), 0.7, 0.7)
    assert tight.upper < 0 and not tight.feasible
    inverted = action_radius((0.3, 0.3, 0.1), (0.02, 0.02, 0.2), 0.5, 0.9)
    assert 0 <= inverted.upper < inverted.lower and not inverted.feasible


def test_given_dimensions_override_the_knowledge_base(client):
    body = _post(client, task="mix", ingredients=["milk"], tool="whisk", container="pot",
                 container_dimensions=[0.5, 0.4, 0.2], tool_dimensions=[0.05, 0.05, 0.3]).get_json()
    assert body["container"]["dimensions"] == [0.5, 0.4, 0.2]
    assert body["container"]["dimensions_source"] == "request"
    assert body["motions"][0]["action_radius"]["upper"] == pytest.approx((0.5 * 0.7 - 0.05) / 2)


def test_dimensions_without_a_named_container(client):
    body = _post(client, task="mix", ingredients=["milk"], tool="fork", container_dimensions=[0.2, 0.2, 0.1]).get_json()
    assert body["container"]["iri"] is None
    assert body["motions"][0]["action_radius"]["upper"] == pytest.approx((0.2 * 0.7 - 0.06) / 2)


def test_several_ingredients_of_one_type_give_that_type_once(client):
    body = _post(client, task="stir", ingredients=["milk", "water", "oil"], tool="wooden spoon",
                 container="pot").get_json()
    assert body["signature"] == ["LiquidIngredient"]
    assert [m["name"] for m in body["motions"]] == ["CircularMotion"]


def test_pancake_batter_uses_the_extension_rule(client):
    body = _post(client, task="whisk", ingredients=["milk", "eggs", "flour", "sugar"], tool="whisk",
                 container="salad bowl").get_json()
    assert body["signature"] == ["LiquidIngredient", "PowderIngredient", "SemiLiquidIngredient"]
    assert body["rule"]["name"] == "WhiskLiquidPowderSemiLiquid"
    assert "Extension" in body["rule"]["comment"]


def test_other_spellings_reach_the_same_answer(client):
    a = _post(client, task="Stirred", ingredients=["Cow's milk", "Flowr"], tool="Wooden Spoon",
              container="cooking pot").get_json()
    b = _post(client, task="stirring task", ingredients=["cow milk", "flour"], tool="WoodenSpoon",
              container="Pot").get_json()
    assert a["motions"] == b["motions"]
    assert a["ingredients"][1]["score"] < 100


def test_task_tree_follows_the_plan(client):
    body = _post(client, task="beat", ingredients=["flour"], tool="wooden spoon", container="pot").get_json()
    actions = [s["action"] for s in body["task_tree"]]
    assert actions == [
        "pick up tool", "go to container", "hold container", "move tool to start pose",
        "execute WhirlstormMotion", "execute HorizontalEllipticalMotion", "put tool down", "done",
    ]
    assert [s["step"] for s in body["task_tree"]] == list(range(1, 9))
    assert body["task_tree"][0]["parameters"]["tool"] == "wooden spoon"
    elliptical = body["task_tree"][5]["parameters"]
    assert elliptical["ellipse_shift"] == 0.04 and elliptical["action_radius"]["upper"] == pytest.approx(0.082)


def test_without_a_tool_the_tree_lists_the_tools_that_fit(client):
    body = _post(client, task="mix", ingredients=["milk"], container="pasta bowl").get_json()
    fitting = body["task_tree"][0]["parameters"]["tools_that_fit"]
    assert "fork" in fitting and "wooden spoon" in fitting
    assert "whisk" not in fitting  # (0.14·0.7 − 0.11)/2 < 0


def test_without_a_container_no_radius_and_a_warning(client):
    body = _post(client, task="fold", ingredients=["butter"], tool="fork").get_json()
    assert body["motions"][0]["action_radius"] is None
    assert body["motions"][0]["feasible"] is None
    assert any("No container" in w for w in body["warnings"])


def test_explanation_lists_rule_and_subsumptions(client):
    body = _post(client, task="stir", ingredients=["milk", "butter"], tool="whisk", container="pot").get_json()
    text = "\n".join(body["explanation"])
    assert "cow milk ⊑ LiquidIngredient" in text
    assert "butter ⊑ SemiLiquidIngredient" in text
    assert "rule StirLiquidSemiLiquid" in text
    assert "WhirlstormMotion ⊑ radius_upper_bound_relative value 0.7" in text


def test_compound_motion_explained_by_its_definition(client):
    body = _post(client, task="stir", ingredients=["butter"], tool="whisk", container="pot").get_json()
    assert body["motion"]["name"] == "WhirlstormThenHorizontal"
    assert any(e.startswith("WhirlstormThenHorizontal ≡") for e in body["explanation"])


def test_every_match_is_reported_with_its_score(client):
    body = _post(client, task="stir", ingredients=["milk"], tool="whisk", container="pot").get_json()
    for match in [body["task"], *body["ingredients"], body["tool"], body["container"]]:
        assert 0 < match["score"] <= 100 and match["input"]


def test_an_abstract_tool_without_default_size_needs_dimensions(client):
    response = _post(client, task="mix", ingredients=["milk"], tool="cutlery", container="pot")
    assert response.status_code == 422
    assert response.get_json()["error"]["code"] == "missing_dimensions"
    ok = _post(client, task="mix", ingredients=["milk"], tool="cutlery", container="pot",
               tool_dimensions=[0.05, 0.03, 0.2])
    assert ok.status_code == 200
