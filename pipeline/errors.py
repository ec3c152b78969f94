"""Errors a user can cause and fix: printed as one line by the CLI, never a traceback."""


class UserError(Exception):
    """A mistake in input, parameters or command line; the message names the culprit."""
