"""lanepilot soak: the real pipeline for minutes or hours, sampled, with faults injected on a seeded schedule."""
