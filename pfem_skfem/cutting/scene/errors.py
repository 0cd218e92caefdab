"""The error of a scene that cannot be run: the message names the key and what is allowed."""

__all__ = ["SceneError"]


class SceneError(ValueError):
    """A scene file is invalid; the message names the key and what is allowed."""
