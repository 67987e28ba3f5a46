"""Errors that the CLI turns into a clear message and a non-zero exit, without a traceback."""

__all__ = ["UserError"]


class UserError(Exception):
    """A mistake in user input (a file, field or flag). The message names what is wrong."""
