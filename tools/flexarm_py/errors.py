"""Errors that end a flexarm command with a message and an exit code (no traceback)."""

from __future__ import annotations


class FlexarmError(Exception):
    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class ConfigError(FlexarmError):
    """Bad configuration, arguments or usage: nothing ran (exit code 2, BAD_CONFIGURATION)."""

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message, exit_code)


def os_error_text(e: OSError) -> str:
    """'<path>: <strerror>' (the message alone when the error names no path)."""
    what = e.strerror or str(e)
    return f"{e.filename}: {what}" if e.filename is not None else what
