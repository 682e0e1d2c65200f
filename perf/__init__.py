"""lanepilot.perf: the perf regression suite (``lanepilot perf``), measured against the in-process pipeline.

Modules, one job each: ``configs`` (what is measured), ``launch`` and ``runner`` (one pinned run of
``lanepilot run``), ``serialport`` (the suite's pty), ``procfs`` and ``sampler`` (CPU and memory from
/proc), ``netns`` (two emulated boards), ``floor`` (a bare Zenoh hop, for reference), ``metrics`` (one
run's figures), ``compare`` (against in-process), ``suite`` (all runs), ``machine`` (what it ran on),
``budgets`` and ``verdicts`` (targets, baseline), ``report`` and ``plot`` (table, figure), ``cli``
(the command). The targets are data, in ``budgets.toml``; the reference figures in ``baseline.json``.
"""
