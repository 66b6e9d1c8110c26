"""The SIL process supervisor (`flexarm run`, `flexarm pil run`): starts the plant and the
firmware (supervise.py, run as `python -m flexarm_py.supervisor.supervise`), injects their
process faults, starts the flooders of `[[faults.flood]]` (flood.py), and the run's network
defaults on the Python side (network.py)."""
