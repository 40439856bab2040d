"""Markdown pieces of the reproductions' results.md files."""

from __future__ import annotations


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    """Lines of a Markdown table.

    >>> table(["a", "b"], [["1", "2"]])
    ['| a | b |', '|---|---|', '| 1 | 2 |']
    """
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def goals_and_figures(goals: list[dict], figures: list[str]) -> list[str]:
    """The closing sections of a reproduction's results.md: its goals (``goal``, ``measured``,
    ``limit``, ``met``; None: not measured) as a table, then its figures and animations."""
    rows = [[g["goal"], "—" if g["measured"] is None else f"{g['measured']:.3g}", f"{g['limit']:.3g}",
             "—" if g["met"] is None else ("yes" if g["met"] else "**no**")] for g in goals]
    md = ["## Goals", ""] + table(["goal", "measured", "limit", "met"], rows)
    md += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figures if f.endswith(".png")]
    md += ["", "## Animations", ""] + [f"![{f}](animations/{f})" for f in figures if f.endswith(".gif")]
    return md
