"""Readers of the tables in docs/knowledge.md, so the tests check the ontology against the documented knowledge."""

from __future__ import annotations

import re
from functools import cache

from conftest import ROOT

KNOWLEDGE = ROOT / "docs" / "knowledge.md"

TYPE_LETTERS = {
    "L": "LiquidIngredient",
    "S": "SemiLiquidIngredient",
    "P": "PowderIngredient",
    "D": "SolidIngredient",
}
MOTION_LETTERS = {
    "W": ["WhirlstormMotion"],
    "C": ["CircularMotion"],
    "H": ["HorizontalEllipticalMotion"],
    "WH": ["WhirlstormMotion", "HorizontalEllipticalMotion"],
    "F": ["FoldingMotion"],
}
NONE = ("—", "-", "")


@cache
def _tables() -> list[list[list[str]]]:
    """Every Markdown table of the page: its rows of cells, header first, separator rows left out."""
    tables: list[list[list[str]]] = []
    current: list[list[str]] | None = None
    for line in KNOWLEDGE.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if not line.startswith("|"):
            current = None
            continue
        if re.fullmatch(r"\|[\s|:-]+\|", line):
            continue
        if current is None:
            current = []
            tables.append(current)
        current.append([c.strip() for c in line.strip("|").split("|")])
    return tables


def _table(*header: str) -> list[dict[str, str]]:
    """The one table whose header row begins with these cells, as dicts keyed by header cell."""
    found = [t for t in _tables() if [c.lower() for c in t[0][: len(header)]] == [h.lower() for h in header]]
    if len(found) != 1:
        raise LookupError(f"{KNOWLEDGE}: expected one table with the header {' | '.join(header)}, found {len(found)}")
    head, *rows = found[0]
    return [dict(zip(head, row, strict=True)) for row in rows]


def rule_table() -> dict[tuple[str, str], list[str] | None]:
    """(task class, signature key) → motions in order, or None for no rule. Keys like 'L+P'."""
    rows = _table("signature", "Mixing", "Stirring", "Beating", "Whisking", "Folding")
    out: dict[tuple[str, str], list[str] | None] = {}
    for row in rows:
        sig = row.pop("signature")
        for task, cell in row.items():
            code = cell.replace("¹", "").strip()
            out[(f"{task}Task", sig)] = None if code in NONE else MOTION_LETTERS[code]
    return out


def signature_types(key: str) -> set[str]:
    return {TYPE_LETTERS[k] for k in key.split("+")}


def expected_motions(task: str, types: set[str]) -> list[str] | None:
    """What the documented rule table says for a task and a set of ingredient types."""
    table = rule_table()
    if "SolidIngredient" in types:
        return table[(task, "any with D")]
    letters = {v: k for k, v in TYPE_LETTERS.items()}
    order = ["L", "P", "S"]
    key = "+".join(sorted((letters[t] for t in types), key=order.index))
    return table[(task, key)]


def members() -> dict[str, list[tuple[str, str | None]]]:
    """Ingredient type → [(label, FoodOn id or None)]."""
    out: dict[str, list[tuple[str, str | None]]] = {}
    for row in _table("ingredient", "type", "FoodOn"):
        foodon = row["FoodOn"] if re.fullmatch(r"FOODON_\d+", row["FoodOn"]) else None
        out.setdefault(f"{row['type']}Ingredient", []).append((row["ingredient"], foodon))
    return out


def verb_forms() -> dict[str, list[str]]:
    """Task class → the verb forms a user may type."""
    return {row["task"]: [v.strip() for v in row["verb forms"].split(",")] for row in _table("task", "verb forms")}


def dimensions() -> dict[str, tuple[float, float, float] | str]:
    """Tool or container class → (x, y, z) from the thesis, or 'decision' for a size the project chose."""
    out: dict[str, tuple[float, float, float] | str] = {}
    for row in _table("object", "kind", "x, y, z (m)"):
        if row["source"].startswith("decision"):
            out[row["object"]] = "decision"
        else:
            x, y, z = (float(n) for n in row["x, y, z (m)"].split(","))
            out[row["object"]] = (x, y, z)
    return out


def motion_parameters() -> dict[str, dict[str, float]]:
    """Motion class → its parameter values."""
    out = {}
    for row in _table("motion", "radius_upper_bound_relative", "radius_lower_bound_relative"):
        params = {name: float(row[name]) for name in ("radius_upper_bound_relative", "radius_lower_bound_relative")}
        for name, value in re.findall(r"(\w+) = (-?[\d.]+)", row["other parameters"]):
            params[name] = float(value)
        out[row["motion"]] = params
    return out
