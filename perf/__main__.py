"""``python -m lanepilot.perf``: the perf suite without the ``lanepilot`` front end."""

from lanepilot.perf.cli import main

raise SystemExit(main())
