"""The plain Python entry point works without Flask."""

from __future__ import annotations

import subprocess
import sys

import pytest

import mixing_kb
from conftest import ROOT
from mixing_kb.core.errors import NoRuleError, RequestError, UnknownNameError


def test_infer_function():
    result = mixing_kb.infer(task="stir", ingredients=["milk", "flour"], tool="whisk", container="pot")
    assert [m.name for m in result.motions] == ["WhirlstormMotion"]
    assert result.motions[0].action_radius.upper == pytest.approx(0.0745)
    assert result.motions[0].feasible is True and result.tool.label == "whisk"


def test_infer_function_dumps_the_apis_json(client):
    request = {"task": "beat", "ingredients": ["flour"], "tool": "wooden spoon", "container": "pot"}
    answer = mixing_kb.infer(**request).model_dump(mode="json")
    assert answer == client.post("/api/infer", json=request).get_json()
    assert answer["motions"][1]["name"] == "HorizontalEllipticalMotion"


def test_infer_function_takes_dimensions_as_tuples():
    result = mixing_kb.infer(task="mix", ingredients=("milk",), tool="fork", container_dimensions=(0.2, 0.2, 0.1))
    assert result.container.dimensions == [0.2, 0.2, 0.1]
    assert result.container.dimensions_source == "request"


def test_infer_function_raises_the_core_errors():
    with pytest.raises(UnknownNameError):
        mixing_kb.infer(task="juggle", ingredients=["milk"])
    with pytest.raises(NoRuleError):
        mixing_kb.infer(task="stir", ingredients=["onion"])
    with pytest.raises(RequestError) as info:
        mixing_kb.infer(task="stir", ingredients=[])
    assert info.value.fields["field"] == "ingredients" and "1 to 50" in info.value.message


def test_the_package_does_not_import_flask():
    code = (
        "import sys, mixing_kb; mixing_kb.infer(task='mix', ingredients=['milk']); "
        "assert 'flask' not in sys.modules, 'mixing_kb imported flask'"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
