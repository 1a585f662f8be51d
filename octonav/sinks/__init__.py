"""Sinks: bag writers, markers, results folders, joints, plots, atomic writes."""
