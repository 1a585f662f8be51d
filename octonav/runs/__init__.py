"""Runs: the per-frame pipeline, the one closed loop, plan, batch on Dask, replay, live."""
