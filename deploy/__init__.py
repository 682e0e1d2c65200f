"""lanepilot.deploy."""
