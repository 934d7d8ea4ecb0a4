"""A run: the builder, the simulation loop, schedules, diagnostics, health, summary."""
