"""The users stage's error, in a module of its own so every user module can raise it."""

from __future__ import annotations

from studio.errors import StudioError


class UserError(StudioError):
    """A simulated user that cannot be made (unknown name, missing or stale policy)."""
