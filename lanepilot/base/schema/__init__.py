"""Every config section's schema: what a key may hold, checked where it is built."""
