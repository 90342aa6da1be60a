"""The goal lines every benchmark ends with, and its exit status."""

from __future__ import annotations

__all__ = ["report"]


def report(goals: list[tuple[str, bool]]) -> int:
    """Print each goal as met or MISSED; 0 when all are met, else 1."""
    print()
    for text, ok in goals:
        print(f"goal {'met ' if ok else 'MISSED'}  {text}")
    return 0 if all(ok for _, ok in goals) else 1
