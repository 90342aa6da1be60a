"""Fuzzy name resolution: labels, synonyms, verb forms and spellings, one category at a time."""

from __future__ import annotations

import pytest

from mixing_kb.core.errors import AmbiguousNameError, UnknownNameError
from mixing_kb.core.knowledge.names import normalize


@pytest.mark.parametrize(
    "text, expected",
    [
        ("stir", "StirringTask"), ("Stirred", "StirringTask"), ("STIRRING", "StirringTask"),
        ("combine", "MixingTask"), ("mixed", "MixingTask"), ("beaten", "BeatingTask"),
        ("whisking", "WhiskingTask"), ("fold", "FoldingTask"), ("folding task", "FoldingTask"),
        ("StirringTask", "StirringTask"), ("stiring", "StirringTask"),
    ],
)
def test_tasks_by_verb_form_label_and_spelling(kb, text, expected):
    assert kb.names["task"].resolve(text).term.name == expected


@pytest.mark.parametrize(
    "text, label",
    [
        ("milk", "cow milk"), ("Cow's milk", "cow milk"), ("eggs", "egg"), ("egg", "egg"),
        ("caster sugar", "sugar"), ("brown sugar", "sugar"), ("yoghurt", "yogurt"),
        ("flowr", "flour"), ("Egg Yolks", "egg yolk"), ("baking-soda", "baking soda"),
        ("liquid", "liquid ingredient"), ("minced meat", "minced meat"),
    ],
)
def test_ingredients_by_label_synonym_and_spelling(kb, text, label):
    assert kb.names["ingredient"].resolve(text).term.label == label


@pytest.mark.parametrize(
    "category, text, name",
    [
        ("tool", "Wooden Spoon", "WoodenSpoon"), ("tool", "WoodenSpoon", "WoodenSpoon"),
        ("tool", "wooden_spoon", "WoodenSpoon"), ("tool", "whisk", "Whisk"), ("tool", "hand mixer", "Handmixer"),
        ("container", "salad bowl", "SaladBowl"), ("container", "small bowl", "PastaBowl"),
        ("container", "pot", "Pot"), ("container", "Pasta Bowl", "PastaBowl"),
    ],
)
def test_tools_and_containers(kb, category, text, name):
    assert kb.names[category].resolve(text).term.name == name


def test_an_exact_name_scores_100_and_a_fuzzy_one_less(kb):
    assert kb.names["ingredient"].resolve("milk").score == 100
    fuzzy = kb.names["ingredient"].resolve("flowr")
    assert 80 <= fuzzy.score < 100


@pytest.mark.parametrize(
    "category, text",
    [("ingredient", "whisk"), ("tool", "milk"), ("container", "whisk"), ("task", "pot"), ("ingredient", "banana")],
)
def test_a_name_is_matched_only_within_its_category(kb, category, text):
    with pytest.raises(UnknownNameError) as info:
        kb.names[category].resolve(text)
    assert info.value.fields["suggestions"], "an unknown name comes with the closest names"
    assert info.value.fields["field"] == category


def test_suggestions_are_best_first(kb):
    with pytest.raises(UnknownNameError) as info:
        kb.names["ingredient"].resolve("chocolate")
    scores = [s["score"] for s in info.value.fields["suggestions"]]
    assert scores == sorted(scores, reverse=True)


def test_equally_close_names_are_ambiguous_not_guessed(kb):
    with pytest.raises(AmbiguousNameError) as info:
        kb.names["ingredient"].resolve("cream")
    labels = {s["label"] for s in info.value.fields["suggestions"][:2]}
    assert labels == {"sour cream", "whipped cream"}


@pytest.mark.parametrize(
    "raw, norm", [("WoodenSpoon", "wooden spoon"), ("  Cow's   MILK ", "cows milk"), ("semi-liquid", "semi liquid")]
)
def test_normalize(raw, norm):
    assert normalize(raw) == norm
