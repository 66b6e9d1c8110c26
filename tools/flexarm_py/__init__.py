"""Implementation of tools/flexarm. Importable with the standard library only.

Public helpers for subcommands:
  flexarm_py.paths.REPO, venv_python()          where things are
  flexarm_py.build.ensure_built(tree) -> Path   bootstrap + configure + build a tree
  flexarm_py.bootstrap.ensure_venv()            create/update .venv
"""
