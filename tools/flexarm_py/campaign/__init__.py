"""Monte Carlo campaigns on Dask (`tools/flexarm campaign ...`, docs/campaigns.md): dispersions.py
(the file and each run's draw), runner.py (one batch of runs, on any worker), results.py (the
table in parts), engine.py (the cluster, submission, progress, resume)."""
