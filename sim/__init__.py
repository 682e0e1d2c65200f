"""lanepilot.sim."""
