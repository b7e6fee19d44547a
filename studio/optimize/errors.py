"""The optimizers' error (a module of its own, so every method can raise it)."""

from studio.errors import StudioError


class OptimizeError(StudioError):
    """An optimization that cannot run as asked (method, design, buttons, budget)."""
