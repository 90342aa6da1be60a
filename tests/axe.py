"""axe-core in the page tests: the WCAG 2 A/AA violations of a page or of a part of it."""

from __future__ import annotations

from pathlib import Path

AXE = Path(__file__).resolve().parents[1] / "node_modules" / "axe-core" / "axe.min.js"
TAGS = ("wcag2a", "wcag2aa", "wcag21a", "wcag21aa")
# Served from the page's own origin, so the page's Content-Security-Policy (script-src 'self') lets it run.
_URL = "/__axe-core.min.js"


def _inject(page) -> None:
    if page.evaluate("typeof window.axe !== 'undefined'"):
        return
    if not AXE.is_file():
        raise FileNotFoundError(f"{AXE} is missing: run npm ci in the project folder")
    page.route(f"**{_URL}", lambda route: route.fulfill(path=str(AXE), content_type="text/javascript"))
    page.add_script_tag(url=_URL)


def violations(page, context: str | None = None, rules: tuple[str, ...] = ()) -> list[dict]:
    """axe-core's WCAG 2 A/AA violations in the page, or in the elements matching the CSS selector context.

    rules names further axe rules to run as well, such as the best-practice "heading-order".
    """
    _inject(page)
    return page.evaluate(
        """async ([context, tags, rules]) => {
            const options = { runOnly: { type: 'tag', values: tags }, resultTypes: ['violations'],
                              rules: Object.fromEntries(rules.map((r) => [r, { enabled: true }])) };
            const result = await axe.run(context ? { include: [[context]] } : document, options);
            return result.violations.map((v) => ({
                id: v.id, impact: v.impact, help: v.help,
                nodes: v.nodes.map((n) => ({ target: n.target.join(' '), html: n.html, summary: n.failureSummary })),
            }));
        }""",
        [context, list(TAGS), list(rules)],
    )


def describe(found: list[dict]) -> str:
    """The violations as lines a person reads in a failed assertion."""
    lines = []
    for v in found:
        lines.append(f"{v['id']} ({v['impact']}): {v['help']}")
        for n in v["nodes"][:5]:
            lines.append(f"    {n['target']}: {n['html'][:160]}")
            lines.append("      " + (n["summary"] or "").replace("\n", "\n      "))
    return "\n".join(lines)
