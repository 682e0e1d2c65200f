"""The launcher layer: starts, supervises and stops a run's processes; in-process mode; recording."""
