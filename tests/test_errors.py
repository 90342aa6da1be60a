"""The exception tree: the tree drawn in core/errors.py's docstring is the class tree, with its statuses and codes."""

from __future__ import annotations

import json
import re

import pytest
from flask import abort

from mixing_kb.core import errors


def _drawn_tree() -> list[tuple[int, str, str]]:
    """(depth, class name, what the closing parentheses say) for each line of the errors docstring's tree."""
    out = []
    for line in errors.__doc__.splitlines():
        found = re.match(r"^[ │├└─]*?([A-Z]\w*Error)\b", line)
        if found:
            note = re.search(r"\(([^()]*)\)\s*$", line)
            out.append(((found.start(1) - 4) // 4, found[1], note[1] if note else ""))
    return out


def test_the_error_tree_in_the_docstring_is_the_class_tree():
    drawn = _drawn_tree()
    assert drawn[0][:2] == (0, "MixingError")
    parents: list[str] = []
    for depth, name, _ in drawn:
        cls = getattr(errors, name)
        del parents[depth:]
        assert len(parents) == depth, name
        if parents:
            assert cls.__bases__ == (getattr(errors, parents[-1]),), name
        parents.append(name)
    assert sorted(name for _, name, _ in drawn) == sorted(errors.__all__)


@pytest.mark.parametrize("name, note", [(name, note) for _, name, note in _drawn_tree() if note])
def test_each_drawn_status_and_code_is_the_classes(name, note):
    cls = getattr(errors, name)
    head = note.split(",")[0].split()
    if head and head[0].isdigit():
        assert cls.status == int(head.pop(0))
    if head:
        assert cls.code == head[0]


# ---- the JSON error handlers cannot fail themselves


class _Unprintable:
    def __str__(self) -> str:
        raise RuntimeError("no words for it")


@pytest.mark.parametrize("message, fields, shown", [
    ("bad \ud800 name", {"input": "x\udfffy"}, {"message": "bad \ufffd name", "input": "x\ufffdy"}),
    ("numbers", {"limit": float("nan"), "most": float("inf"), "huge": 10**5000},
     {"limit": "nan", "most": "inf", "huge": "a number too long to show"}),
    ("things", {"ids": {"b"}, "pair": ("a", 1), "odd": _Unprintable(), "nested": {1: [b"raw"]}},
     {"ids": ["b"], "pair": ["a", 1], "odd": "_Unprintable", "nested": {"1": ["b'raw'"]}}),
])
def test_an_error_json_cannot_carry_is_cleaned_not_a_500(app, message, fields, shown):
    def fail():
        raise errors.UnknownNameError(message, **fields)

    app.add_url_rule("/api/failing", view_func=fail)
    response = app.test_client().get("/api/failing")
    assert response.status_code == 422
    body = json.loads(response.get_data().decode("utf-8"))  # strict: valid UTF-8 and valid JSON
    assert body["error"]["code"] == "unknown_name"
    for key, value in shown.items():
        assert body["error"][key] == value


def test_a_werkzeug_error_with_a_surrogate_is_clean_json(app):
    def fail():
        abort(400, description="no \udc80 here")

    app.add_url_rule("/api/failing", view_func=fail)
    response = app.test_client().get("/api/failing")
    assert response.status_code == 400
    assert json.loads(response.get_data().decode("utf-8"))["error"]["message"] == "no \ufffd here"


def test_an_unexpected_error_with_a_surrogate_is_a_json_500(app):
    def fail():
        raise RuntimeError("broke on \ud800")

    app.add_url_rule("/api/failing", view_func=fail)
    app.testing = False  # as served: the error is answered, not raised into the test
    response = app.test_client().get("/api/failing")
    assert response.status_code == 500
    assert json.loads(response.get_data().decode("utf-8"))["error"]["code"] == "internal_error"
