"""The one family of errors that the command line turns into exit status 2 and one line."""


class StudioError(ValueError):
    """Bad input or a missing prerequisite; the message names the value and what was expected."""
