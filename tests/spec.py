"""Readers of the tables in ../shared/spec/mixing-knowledge.md, so tests check against the spec itself."""

from __future__ import annotations

import re

from conftest import shared_path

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


def _text() -> str:
    return shared_path("spec", "mixing-knowledge.md").read_text(encoding="utf-8")


def _section(title_start: str) -> str:
    text = _text()
    start = text.index(f"## {title_start}")
    end = text.find("\n## ", start + 3)
    return text[start : end if end > 0 else None]


def _rows(section: str) -> list[list[str]]:
    rows = []
    for line in section.splitlines():
        line = line.strip()
        if line.startswith("|") and not re.fullmatch(r"\|[\s|:-]+\|", line):
            rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def rule_table() -> dict[tuple[str, str], list[str] | None]:
    """(task class, signature key) → motions in order, or None for no rule. Keys like 'L+P'."""
    rows = _rows(_section("4. The rules"))
    header = rows[0]
    tasks = [f"{h}Task" for h in header[1:]]
    out: dict[tuple[str, str], list[str] | None] = {}
    for row in rows[1:]:
        sig = row[0]
        for task, cell in zip(tasks, row[1:]):
            code = cell.replace("¹", "").strip()
            out[(task, sig)] = None if code in ("—", "-") else MOTION_LETTERS[code]
    return out


def signature_types(key: str) -> set[str]:
    return {TYPE_LETTERS[k] for k in key.split("+")}


def expected_motions(task: str, types: set[str]) -> list[str] | None:
    """What the spec's rule table says for a task and a set of ingredient types."""
    table = rule_table()
    if "SolidIngredient" in types:
        return table[(task, "any with D")]
    letters = {v: k for k, v in TYPE_LETTERS.items()}
    order = ["L", "P", "S"]
    key = "+".join(sorted((letters[t] for t in types), key=order.index))
    return table[(task, key)]


def members() -> dict[str, list[tuple[str, str | None]]]:
    """Ingredient type → [(label, FoodOn id or None)] from section 2."""
    out: dict[str, list[tuple[str, str | None]]] = {}
    section = _section("2. Taxonomy")
    for row in _rows(section):
        if row[0] in ("Liquid", "SemiLiquid", "Powder", "Solid"):
            items = []
            for part in row[1].split(","):
                m = re.fullmatch(r"\s*(.+?)(?:\s+(FOODON_\d+))?\s*", part)
                items.append((m.group(1), m.group(2)))
            out[f"{row[0]}Ingredient"] = items
    return out


def verb_forms() -> dict[str, list[str]]:
    out = {}
    for row in _rows(_section("2. Taxonomy")):
        if row[0].endswith("Task"):
            out[row[0]] = [v.strip() for v in row[1].split(",")]
    return out


def dimensions() -> dict[str, tuple[float, float, float] | str]:
    """Object name as written in the spec → (x, y, z) or 'decision'."""
    out = {}
    for row in _rows(_section("2. Taxonomy")):
        if len(row) == 2 and re.match(r"^[\d.]+,\s*[\d.]+,\s*[\d.]+", row[1]):
            nums = [float(n) for n in re.findall(r"\d+\.\d+|\d+", row[1])[:3]]
            out[row[0].split(" (")[0]] = tuple(nums)
        elif len(row) == 2 and row[1] == "decision":
            for name in row[0].split(","):
                out[name.strip()] = "decision"
    return out


def motion_parameters() -> dict[str, dict[str, float]]:
    out = {}
    for row in _rows(_section("3. Motions")):
        if not row[0].endswith("Motion"):
            continue
        params = {"radius_upper_bound_relative": float(row[1]), "radius_lower_bound_relative": float(row[2])}
        for name, value in re.findall(r"(\w+) ([\d.]+)", row[3] if len(row) > 3 else ""):
            params[name] = float(value)
        out[row[0]] = params
    return out
