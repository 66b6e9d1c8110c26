"""The subcommands of tools/flexarm, one module each, named after the subcommand
(commands/run.py is `flexarm run`). cli.py imports every module here, sorted by name, and
calls its `register(subparsers)`; module top levels import the standard library only."""
