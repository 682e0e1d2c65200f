"""Evaluation: ``lanepilot eval`` scores the lane detector on real labelled frames and real video.

Modules, one job each: ``labels`` (the three label formats), ``scoring`` (found / both / error, Wilson
intervals), ``detector`` (the stage cores at a camera profile's working size), ``runner`` (frames ->
scores, per source), ``report`` and ``plots`` (table, results.json, overlays, histogram),
``labelled`` and ``video`` (the two modes), ``cli`` (the subcommand).
"""

from .cli import register

__all__ = ["register"]
