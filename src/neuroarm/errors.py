"""Errors a user can cause (bad file, bad option); the CLI maps them to exit status 2."""


class UserError(ValueError):
    """A problem with the user's input, with a one-line message naming the file, row or field."""
