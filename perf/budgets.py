"""The budgets file (``budgets.toml``) as checked dataclasses: targets, their scope, baseline tolerances.

A target bounds one metric from one side. A wrong file is a one-line error naming the file and the
target, like the rest of lanepilot's config.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lanepilot.base.config import ConfigError

BUDGETS_FILE = Path(__file__).resolve().parent / "budgets.toml"


class BudgetError(ConfigError):
    """The budgets file is malformed; the message names the file and the entry."""


@dataclass(frozen=True)
class Target:
    metric: str
    limit: float
    at_least: bool
    """True: the metric must be >= limit (higher is better); False: <= limit."""
    why: str

    def passes(self, value: float) -> bool:
        if math.isnan(value):
            return False
        return value >= self.limit if self.at_least else value <= self.limit

    def worse_by(self, value: float, reference: float) -> float:
        """How much worse ``value`` is than ``reference`` in this target's direction (<= 0: not worse)."""
        return reference - value if self.at_least else value - reference

    @property
    def bound(self) -> str:
        return f"{'>=' if self.at_least else '<='} {self.limit:g}"


@dataclass(frozen=True)
class Budgets:
    pinning: str
    targets: tuple[Target, ...]
    relative_tolerance: float
    absolute_tolerance: dict[str, float]
    source: str

    def tolerance(self, metric: str, reference: float) -> float:
        return max(self.relative_tolerance * abs(reference), self.absolute_tolerance.get(metric, 0.0))


def _target(entry: Any, where: str) -> Target:
    if not isinstance(entry, dict) or not isinstance(entry.get("metric"), str):
        raise BudgetError(f"{where}: needs metric = \"name\"")
    bounds = [k for k in ("min", "max") if k in entry]
    if len(bounds) != 1 or not isinstance(entry[bounds[0]], int | float) or isinstance(entry[bounds[0]], bool):
        raise BudgetError(f"{where} ({entry['metric']}): needs exactly one numeric min or max")
    return Target(entry["metric"], float(entry[bounds[0]]), bounds[0] == "min", str(entry.get("why", "")))


def load_budgets(path: Path = BUDGETS_FILE) -> Budgets:
    try:
        data = tomllib.loads(path.read_text())
    except OSError as error:
        raise BudgetError(f"{path}: cannot read: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise BudgetError(f"{path}: not valid TOML: {error}") from None
    entries = data.get("target")
    if not isinstance(entries, list) or not entries:
        raise BudgetError(f"{path}: no [[target]] entries")
    targets = tuple(_target(e, f"{path}: [[target]] #{i + 1}") for i, e in enumerate(entries))
    names = [t.metric for t in targets]
    if len(set(names)) != len(names):
        raise BudgetError(f"{path}: a metric has more than one target")
    baseline = data.get("baseline", {})
    absolute = baseline.get("absolute", {})
    if not all(isinstance(v, int | float) for v in absolute.values()):
        raise BudgetError(f"{path}: [baseline.absolute] values must be numbers")
    return Budgets(
        pinning=str(data.get("scope", {}).get("pinning", "0,1")),
        targets=targets,
        relative_tolerance=float(baseline.get("relative", 0.25)),
        absolute_tolerance={k: float(v) for k, v in absolute.items()},
        source=str(path),
    )
