"""lanepilot.perf."""
