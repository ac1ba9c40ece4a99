"""Experiments on the episode: scenarios, the planner benchmark (the paper's tables), batch sweeps on
Dask, the real-map suite and the BARN challenge."""
