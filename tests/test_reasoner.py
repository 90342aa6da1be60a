"""The HermiT path agrees with the fast path on all 75 task × signature pairs."""

from __future__ import annotations

import shutil
import threading
from itertools import combinations

import pytest

from mixing_kb.core.errors import NoRuleError
from mixing_kb.core.knowledge import InferenceRequest
from mixing_kb.core.knowledge.base import MIX
from probes import HANG_S, wait_until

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



def _call(url: str, body: dict) -> tuple[int, dict, dict]:
    """One POST to a live server: status, headers, JSON body."""
    import json
    import urllib.error
    import urllib.request

    asked = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                   headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(asked, timeout=HANG_S) as response:
            return response.status, dict(response.headers), json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), json.loads(exc.read())


def test_hermit_runs_one_at_a_time_refuses_past_its_queue_and_never_holds_up_the_fast_path(tmp_path):
    from app import create_app
    from chromium import serve
    from mixing_kb.core.knowledge import reasoner

    app = create_app({"INSTANCE_PATH": str(tmp_path / "instance"), "HERMIT_RUNNING": 1, "HERMIT_WAITING": 2,
                      "HERMIT_WAIT_S": HANG_S})
    hermit = app.extensions["admission"]["hermit"]
    body = {"task": "stir", "ingredients": ["milk", "butter"], "tool": "whisk", "container": "pot"}
    answers: list = []
    with serve(app) as url:
        def ask() -> None:
            answers.append(_call(f"{url}/api/infer", {**body, "reasoner": "hermit"}))

        clients = [threading.Thread(target=ask) for _ in range(3)]
        with reasoner._LOCK:  # owlready2's lock, taken here so that the admitted run stays inside HermiT
            clients[0].start()
            wait_until(lambda: answers or hermit.in_use == 1, "one HermiT run admitted")
            for client in clients[1:]:
                client.start()
            wait_until(lambda: answers or hermit.queued == 2, "two more HermiT requests waiting")
            status, headers, refused = _call(f"{url}/api/infer", {**body, "reasoner": "hermit"})
            assert answers == []  # refused at once, while the admitted run has not answered
            assert status == 503 and refused["error"]["code"] == "busy" and refused["error"]["kind"] == "hermit"
            assert headers["Retry-After"] == str(refused["error"]["retry_after_s"])
            assert "1 hermit jobs are running and 2 waiting" in refused["error"]["message"]
            status, _, fast = _call(f"{url}/api/infer", body)
            assert status == 200 and fast["reasoner"] == "fast"
            assert answers == [] and hermit.in_use == 1 and hermit.queued == 2
        for client in clients:
            client.join(HANG_S)
    assert [status for status, _, _ in answers] == [200, 200, 200]
    assert all(a["motions"] == fast["motions"] and a["reasoner"] == "hermit" for _, _, a in answers)
