"""A run's LCM event logs on the Python side: reading them into numpy arrays (lcmlog.py,
lcm_arrays.py), the one table per channel (tables.py), and those tables as MCAP and CSV
files (exporters.py)."""
