"""Targets, verdicts and the markdown tables: pure, so the rules a bench is judged by are tested alone.

A bench hands back a ``BenchResult``: a table of rows, each row with the checks its figures must
pass. A row's mark is ``pass`` when every check passed, ``FAIL`` when one did not, and ``-`` when it
has no target (a figure shown for information). A figure that could not be measured (no frames, a
run that failed) fails its check: a target that cannot be shown met is not met.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "PASS",
    "FAIL",
    "NO_TARGET",
    "BenchResult",
    "Check",
    "Row",
    "at_least",
    "at_most",
    "equal",
    "format_markdown",
    "missed_checks",
    "pct",
    "rate_text",
]

PASS = "pass"
FAIL = "**FAIL**"
NO_TARGET = "-"

_OPS: dict[str, Callable[[float, float], bool]] = {">=": operator.ge, "<=": operator.le, "==": operator.eq}


@dataclass(frozen=True)
class Check:
    """One figure against one target: ``value op limit`` (``value`` None: not measured, so failed)."""

    name: str
    value: float | None
    op: str
    limit: float
    unit: str = ""
    shown: str = ""
    """The target's text when ``name op limit`` reads badly (``completed`` for ``completed == 1``)."""

    def __post_init__(self) -> None:
        if self.op not in _OPS:
            raise ValueError(f"op must be one of {', '.join(_OPS)}, got {self.op!r}")

    @property
    def passed(self) -> bool:
        return self.value is not None and _OPS[self.op](self.value, self.limit)

    @property
    def target(self) -> str:
        """The target as the table shows it, e.g. ``both lanes >= 90%``."""
        if self.shown:
            return self.shown
        return f"{self.name} {self.op} {_number(self.limit)}{self.unit}"

    def describe(self) -> str:
        """The measured figure beside its target, for the list of misses."""
        if self.value is None:
            got = "not measured"
        else:
            got = f"{_number(self.value)}{self.unit}" if not self.shown else ("yes" if self.passed else "no")
        return f"{self.target}: {got}"

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "value": self.value, "op": self.op, "limit": self.limit, "unit": self.unit,
                "passed": self.passed}


def at_least(name: str, value: float | None, limit: float, unit: str = "") -> Check:
    return Check(name, value, ">=", limit, unit)


def at_most(name: str, value: float | None, limit: float, unit: str = "") -> Check:
    return Check(name, value, "<=", limit, unit)


def equal(name: str, value: float | None, limit: float, unit: str = "") -> Check:
    return Check(name, value, "==", limit, unit)


@dataclass(frozen=True)
class Row:
    """One table row: its cells (as the columns) and the checks its figures must pass."""

    cells: tuple[str, ...]
    checks: tuple[Check, ...] = ()
    data: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def mark(self) -> str:
        if not self.checks:
            return NO_TARGET
        return PASS if all(c.passed for c in self.checks) else FAIL

    @property
    def target(self) -> str:
        return "; ".join(c.target for c in self.checks) or NO_TARGET


@dataclass
class BenchResult:
    """One bench's outcome: a table (columns, rows), notes under it, or why it was skipped."""

    name: str
    title: str
    columns: tuple[str, ...] = ()
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    skipped: str | None = None
    seconds: float = 0.0
    estimate_s: float | None = None
    details: dict[str, Any] = field(default_factory=dict)
    label_cells: int = 2
    """How many leading cells name a row in the list of misses (source and half; world, track, case)."""

    def __post_init__(self) -> None:
        for row in self.rows:
            self._check_width(row)

    def _check_width(self, row: Row) -> None:
        if len(row.cells) != len(self.columns):
            raise ValueError(f"{self.name}: row {row.cells} has {len(row.cells)} cells for {len(self.columns)} columns")

    def add(self, row: Row) -> None:
        self._check_width(row)
        self.rows.append(row)

    @property
    def passed(self) -> bool | None:
        """True when every check passed, False when one failed, None when skipped or without checks."""
        checks = [c for r in self.rows for c in r.checks]
        if self.skipped is not None or not checks:
            return None
        return all(c.passed for c in checks)

    def as_dict(self) -> dict[str, Any]:
        return {
            "title": self.title,
            "skipped": self.skipped,
            "passed": self.passed,
            "seconds": round(self.seconds, 1),
            "estimate_s": None if self.estimate_s is None else round(self.estimate_s),
            "columns": list(self.columns),
            "rows": [{"cells": list(r.cells), "target": r.target, "mark": r.mark,
                      "checks": [c.as_dict() for c in r.checks], **r.data} for r in self.rows],
            "notes": self.notes,
            "details": self.details,
        }


def missed_checks(results: Sequence[BenchResult]) -> list[str]:
    """Every failed check, as ``bench: row: target: measured`` lines, in table order."""
    out = []
    for result in results:
        if result.skipped is not None:
            continue
        for row in result.rows:
            for check in row.checks:
                if not check.passed:
                    out.append(f"{result.name}: {' '.join(row.cells[:result.label_cells])}: {check.describe()}")
    return out


def _escape(text: str) -> str:
    return text.replace("|", "\\|")


def format_markdown(result: BenchResult) -> str:
    """The bench's section of ``tables.md``: a heading, the table with target and mark, then notes."""
    lines = [f"## {result.title}", ""]
    if result.skipped is not None:
        lines += [f"Skipped: {result.skipped}", ""]
        return "\n".join(lines)
    header = (*result.columns, "target", "pass")
    lines.append("| " + " | ".join(_escape(h) for h in header) + " |")
    lines.append("|" + "---|" * len(header))
    for row in result.rows:
        cells = (*row.cells, row.target, row.mark)
        lines.append("| " + " | ".join(_escape(c) for c in cells) + " |")
    lines.append("")
    if result.notes:
        lines += [*result.notes, ""]
    took = f"Took {result.seconds:.0f} s"
    if result.estimate_s is not None:
        took += f" (estimated {result.estimate_s:.0f} s)"
    lines += [took + ".", ""]
    return "\n".join(lines)


def pct(value: float | None, digits: int = 0) -> str:
    """A fraction as a percentage, ``-`` when unknown."""
    return "-" if value is None else f"{100 * value:.{digits}f}%"


def rate_text(k: int, n: int, low: float | None, high: float | None) -> str:
    """``97% [84-99] 30/31``: a rate with its 95% interval and counts, ``-`` with nothing scored."""
    if n == 0 or low is None or high is None:
        return "-"
    return f"{100 * k / n:.0f}% [{100 * low:.0f}-{100 * high:.0f}] {k}/{n}"


def _number(value: float) -> str:
    if float(value).is_integer():
        return str(int(value))
    return f"{value:.1f}" if abs(value) >= 10 else f"{value:.2f}".rstrip("0").rstrip(".")
