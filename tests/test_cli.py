"""The `flask --app app infer` command, in process and as the README writes it."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT


def test_readable_answer(app):
    result = app.test_cli_runner().invoke(args=[
        "infer", "--task", "stir", "--ingredient", "milk", "--ingredient", "flour",
        "--tool", "whisk", "--container", "pot",
    ])
    assert result.exit_code == 0, result.output
    assert "WhirlstormMotion" in result.output
    assert "radius 0.0745..0 m" in result.output
    assert "1. pick up tool" in result.output


def test_json_answer_is_the_api_json(app, client):
    result = app.test_cli_runner().invoke(args=[
        "infer", "--task", "beat", "--ingredient", "flour", "--tool", "wooden spoon", "--container", "pot", "--json",
    ])
    assert result.exit_code == 0
    body = {"task": "beat", "ingredients": ["flour"], "tool": "wooden spoon", "container": "pot"}
    api = client.post("/api/infer", json=body).get_json()
    assert json.loads(result.output) == api


def test_infeasible_tool_is_said_plainly(app):
    result = app.test_cli_runner().invoke(args=[
        "infer", "--task", "mix", "--ingredient", "milk", "--tool", "whisk", "--container", "pasta bowl",
    ])
    assert result.exit_code == 0
    assert "DOES NOT FIT" in result.output and "Warning" in result.output


def test_unknown_name_exits_2_with_suggestions(app):
    result = app.test_cli_runner().invoke(args=["infer", "--task", "stir", "--ingredient", "flowers"])
    assert result.exit_code == 2
    assert "unknown_name" in result.output and "Closest:" in result.output


def test_no_rule_as_json(app):
    result = app.test_cli_runner().invoke(args=["infer", "--task", "stir", "--ingredient", "onion", "--json"])
    assert result.exit_code == 2
    assert json.loads(result.output)["error"]["code"] == "no_rule"


def test_the_documented_command_line(tmp_path):
    cmd = [sys.executable, "-m", "flask", "--app", "app", "infer", "--task", "stir", "--ingredient", "milk",
           "--ingredient", "flour", "--tool", "whisk", "--container", "pot"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Rule         StirLiquidPowder" in done.stdout
