"""What the tests in tests/py share that is not a test: the paths of the repository and the
build tree under test (paths.py), the network-namespace probe (netns.py), the SIL run harness
(sil.py), the fault-run helpers (faults.py, process_faults.py), the parser of the commands the
docs show (doc_commands.py), and the scripts the tests start as processes (lossy_peer.py,
lossy_can_peer.py, sil_inject.py). pytest collects nothing here (no test_*.py)."""
