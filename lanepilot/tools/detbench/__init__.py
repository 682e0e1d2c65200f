"""``lanepilot bench-detector``: every benchmark of the lane detector (issue 14) from one command.

Modules, one job each: ``verdict`` (checks, targets, the markdown tables; pure), ``settings`` (what a
run is asked to do), a module per bench (``real``, ``simsets``, ``closedloop``, ``sequence``, ``cost``),
``worlds`` (the simulator's worlds), ``plan`` (how long each bench should take), ``bench`` (runs them
and writes ``tables.md`` and ``results.json``) and ``cli`` (the subcommand).
"""

from .cli import register

__all__ = ["register"]
