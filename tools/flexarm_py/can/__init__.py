"""The arm's CAN bus on the Python side: the DBC files of firmware/drivers/can (dbc.py) and a
SIL run's CAN frames as a .blf or .asc file (export.py)."""
