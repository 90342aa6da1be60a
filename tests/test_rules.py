"""The compiled rule table: exactly one rule per (task, signature), as the spec's rule table says."""

from __future__ import annotations

from itertools import combinations

import pytest
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import RDF, RDFS

import spec
from conftest import data_path
from mixing_kb.core.errors import KnowledgeBaseError
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY, KnowledgeBase
from mixing_kb.core.knowledge.base import MIX, local_name
from mixing_kb.core.knowledge.rules import SWRL

TYPES = ["LiquidIngredient", "PowderIngredient", "SemiLiquidIngredient", "SolidIngredient"]
SIGNATURES = [frozenset(c) for n in range(1, 5) for c in combinations(TYPES, n)]
TASKS = ["MixingTask", "StirringTask", "BeatingTask", "WhiskingTask", "FoldingTask"]


def _motions(kb, rule):
    motion = kb.motions[rule.motion]
    return [local_name(p) for p in (motion.parts or (motion.iri,))]


def test_there_are_75_task_signature_pairs():
    assert len(SIGNATURES) * len(TASKS) == 75


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("signature", SIGNATURES, ids=lambda s: "+".join(sorted(t[0:2] for t in s)))
def test_table_agrees_with_the_spec(kb, task, signature):
    rule = kb.rules.lookup(str(MIX[task]), frozenset(str(MIX[t]) for t in signature))
    expected = spec.expected_motions(task, set(signature))
    if expected is None:
        assert rule is None
    else:
        assert rule is not None, f"no rule for {task} {sorted(signature)}"
        assert _motions(kb, rule) == expected


def test_the_exact_rule_wins_over_its_subsets(kb):
    # Stirring milk and butter: the L and S rules would also fire in a monotonic reasoner.
    rule = kb.rules.lookup(str(MIX.StirringTask), frozenset({str(MIX.LiquidIngredient), str(MIX.SemiLiquidIngredient)}))
    assert rule.name == "StirLiquidSemiLiquid"


def test_folding_covers_every_signature_with_one_rule(kb):
    names = {kb.rules.lookup(str(MIX.FoldingTask), frozenset(str(MIX[t]) for t in s)).name for s in SIGNATURES}
    assert names == {"Folding"}


def test_supported_lists_the_signatures_with_rules(kb):
    supported = kb.rules.supported(str(MIX.StirringTask))
    assert ["LiquidIngredient"] in supported
    assert ["LiquidIngredient", "PowderIngredient", "SemiLiquidIngredient"] in supported
    assert not any("SolidIngredient" in s for s in supported)
    assert len(supported) == 7


def test_rule_text_reads_like_protege(kb):
    rule = kb.rules.rules[str(MIX.StirLiquid)]
    assert rule.text == (
        "StirringTask(?x) ^ LiquidIngredient(?ing1) ^ hasIngredient(?x, ?ing1) ^ Motion(?motion) "
        "^ performMotion(?x, ?motion) -> CircularMotion(?motion)"
    )


def test_the_published_miswired_rule_is_refused():
    # The original StirLiquidPowder binds hasIngredient to ?ing1 twice; the powder is never linked.
    with pytest.raises(KnowledgeBaseError, match="StirLiquidPowder"):
        _ = KnowledgeBase.from_file(data_path("ontologies", "reference", "mixing-original.owl")).rules


def _graph_with_extra_rule(name, head):
    g = Graph().parse(DEFAULT_ONTOLOGY, format="xml")
    src = next(s for s in g.subjects(RDF.type, SWRL.Imp) if str(s).endswith("#StirLiquid"))
    new = URIRef(str(MIX[name]))
    g.add((new, RDF.type, SWRL.Imp))
    g.add((new, RDFS.label, Literal(name)))
    g.add((new, SWRL.body, g.value(src, SWRL.body)))
    head_atom = g.value(g.value(src, SWRL.head), RDF.first)
    from rdflib import BNode
    from rdflib.collection import Collection

    atom = BNode()
    g.add((atom, RDF.type, SWRL.ClassAtom))
    g.add((atom, SWRL.classPredicate, MIX[head]))
    g.add((atom, SWRL.argument1, g.value(head_atom, SWRL.argument1)))
    lst = BNode()
    Collection(g, lst, [atom])
    g.add((new, SWRL.head, lst))
    return g


def test_two_rules_disagreeing_on_one_signature_are_refused():
    g = _graph_with_extra_rule("StirLiquidAgain", "WhirlstormMotion")
    with pytest.raises(KnowledgeBaseError, match="disagree"):
        _ = KnowledgeBase(g).rules


def test_a_duplicate_rule_that_agrees_is_accepted():
    g = _graph_with_extra_rule("StirLiquidAgain", "CircularMotion")
    assert KnowledgeBase(g).rules.lookup(str(MIX.StirringTask), frozenset({str(MIX.LiquidIngredient)})) is not None


def test_an_ontology_without_rules_is_refused():
    g = Graph().parse(DEFAULT_ONTOLOGY, format="xml")
    for rule in list(g.subjects(RDF.type, SWRL.Imp)):
        g.remove((rule, None, None))
    with pytest.raises(KnowledgeBaseError, match="no SWRL rules"):
        _ = KnowledgeBase(g).rules
