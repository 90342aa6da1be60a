"""The HermiT path agrees with the fast path on all 75 task × signature pairs."""

from __future__ import annotations

import shutil
from itertools import combinations

import pytest

from mixing_kb.core.errors import NoRuleError
from mixing_kb.core.knowledge import InferenceRequest
from mixing_kb.core.knowledge.base import MIX

pytestmark = pytest.mark.skipif(shutil.which("java") is None, reason="HermiT needs a Java runtime")

# Two members per type, alternated, so more than one class of each type goes through HermiT.
MEMBERS = {
    "LiquidIngredient": ["milk", "water"],
    "PowderIngredient": ["flour", "sugar"],
    "SemiLiquidIngredient": ["butter", "egg yolk"],
    "SolidIngredient": ["onion", "bacon"],
}
TASKS = ["mix", "stir", "beat", "whisk", "fold"]
SIGNATURES = [c for n in range(1, 5) for c in combinations(sorted(MEMBERS), n)]
PAIRS = [(t, s) for t in TASKS for s in SIGNATURES]


def _request(task, signature, index, reasoner):
    ingredients = [MEMBERS[t][index % 2] for t in signature]
    return InferenceRequest.of(task=task, ingredients=ingredients, tool="wooden spoon", container="pot",
                               reasoner=reasoner)


def _answer(engine, request):
    try:
        result = engine.infer(request)
    except NoRuleError as exc:
        return ("no_rule", tuple(exc.fields["signature"]))
    return [(m.name, m.parameters, m.action_radius) for m in result.motions]


def test_there_are_75_pairs():
    assert len(PAIRS) == 75


@pytest.mark.parametrize("index, pair", list(enumerate(PAIRS)), ids=[f"{t}-{'+'.join(s)}" for t, s in PAIRS])
def test_hermit_agrees_with_the_fast_path(engine, index, pair):
    task, signature = pair
    fast = _answer(engine, _request(task, signature, index, "fast"))
    hermit = _answer(engine, _request(task, signature, index, "hermit"))
    assert hermit == fast


def test_hermit_path_through_the_api(client):
    body = {"task": "stir", "ingredients": ["milk", "butter"], "tool": "whisk", "container": "pot"}
    fast = client.post("/api/infer", json=body).get_json()
    hermit = client.post("/api/infer", json={**body, "reasoner": "hermit"}).get_json()
    assert hermit["reasoner"] == "hermit"
    assert {k: v for k, v in hermit.items() if k != "reasoner"} == {k: v for k, v in fast.items() if k != "reasoner"}


def test_all_rules_at_once_give_conflicting_motions(engine):
    # What the thesis's tool did: every rule at once. SWRL is monotonic, so the L, S and L+S rules all fire.
    reasoned = engine.reasoner.classify(
        str(MIX.StirringTask),
        [engine.kb.names["ingredient"].resolve(n).term.iri for n in ("milk", "butter")],
        rule=None,
    )
    inferred = {r.inferred.rsplit("#", 1)[-1] for r in reasoned}
    assert inferred == {"CircularMotion", "WhirlstormMotion", "WhirlstormThenHorizontal"}


def test_without_java_the_reasoner_path_says_so_and_the_fast_path_works(client, monkeypatch):
    import owlready2

    monkeypatch.setattr(owlready2, "JAVA_EXE", "/nonexistent/java")
    body = {"task": "stir", "ingredients": ["milk"], "tool": "whisk", "container": "pot"}
    response = client.post("/api/infer", json={**body, "reasoner": "hermit"})
    assert response.status_code == 503
    err = response.get_json()["error"]
    assert err["code"] == "reasoner_unavailable"
    assert "Java" in err["message"]
    assert client.post("/api/infer", json=body).status_code == 200

