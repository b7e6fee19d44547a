"""The one family of errors that the command line turns into exit status 2 and one line:
``StudioError`` and the stages' own kinds of it (``UserError``, ``OptimizeError``)."""


class StudioError(ValueError):
    """Bad input or a missing prerequisite; the message names the value and what was expected."""


class UserError(StudioError):
    """A simulated user that cannot be made (unknown name, missing or stale policy)."""


class OptimizeError(StudioError):
    """An optimization that cannot run as asked (method, design, buttons, budget)."""
