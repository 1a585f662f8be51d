"""Simulation: worlds, simulated sensors, scenarios, random worlds, recordings with truth."""
