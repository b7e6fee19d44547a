"""The one family of errors that the command line turns into exit status 2 and one line:
``StudioError`` and the optimizers' ``OptimizeError`` (the users stage keeps its
``UserError`` in ``studio.users.errors``)."""


class StudioError(ValueError):
    """Bad input or a missing prerequisite; the message names the value and what was expected."""


class OptimizeError(StudioError):
    """An optimization that cannot run as asked (method, design, buttons, budget)."""
