"""Sources → stages → sinks: readers, simulation, closed loop, batch, live, evaluation, the CLI."""
