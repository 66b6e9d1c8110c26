"""Computations on runs and on the model: a run's figures of merit (metrics.py), pass/fail
against the configuration's [requirements] (requirements.py), the figures of the printed
summary (summary.py), the paper's comparison cases (compare_cases.py), and the offline AVSC
gain design (gains.py)."""
