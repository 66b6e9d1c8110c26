"""What every run-like command (`run`, `sim`, `compare`, `pil run`, campaigns) shares: the
resolved configuration (config.py), the shared options and their checks (options.py), the run
directory and its status (directory.py), the provenance of a run (provenance.py), and in-process
runs without a process or a log file (native_sim.py)."""
