"""The development machinery behind the front door: Debian packages, the venv and the re-exec
into it (bootstrap.py), the CMake build trees (build.py), and README.md's generated sections
(readme.py)."""
