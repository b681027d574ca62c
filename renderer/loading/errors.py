"""What loading raises and warns, and the one-line form of its messages.

Every message names the file it is about and fits on one line: the command line prints it after
``renderer: error:`` or ``renderer: warning:``, and a service logs it as one record.
"""
from __future__ import annotations

import warnings


class SceneLoadError(ValueError):
    """A scene file that cannot be used: unsupported, empty, malformed or with invalid data."""


class SceneFileNotFoundError(FileNotFoundError):
    """A scene file, or a file it needs (a glTF buffer), does not exist."""

    def __str__(self):  # plain one-line message, not FileNotFoundError's "[Errno ...]" form
        return str(self.args[0]) if self.args else ""


class SceneLoadWarning(UserWarning):
    """Something in a scene file was skipped (a missing texture, an unsupported camera ...)."""


def warn(message: str) -> None:
    """Issue `message` as a SceneLoadWarning."""
    warnings.warn(message, SceneLoadWarning, stacklevel=3)


def one_line(exc: BaseException) -> str:
    """An exception's message on one line; its type's name when it has none."""
    text = " ".join(str(exc).split())
    return text if text else type(exc).__name__
