"""Errors that end a flexarm command with a message and an exit code (no traceback)."""

from __future__ import annotations


class FlexarmError(Exception):
    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code
