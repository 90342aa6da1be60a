"""The exception tree: the tree drawn in core/errors.py's docstring is the class tree, with its statuses and codes."""

from __future__ import annotations

import re

import pytest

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
