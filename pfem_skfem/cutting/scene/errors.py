"""The error of a scene that cannot be run: the message names the key and what is allowed."""

__all__ = ["SceneError"]


class SceneError(ValueError):
    """A scene file is invalid; the message names the key and what is allowed.

    Parameters
    ----------
    message : str
        One problem, or (with ``problems``) a heading.
    problems : list of str, optional
        Every problem found, one line each, when a scene has several: the message lists them all,
        so that a user fixes a file in one go instead of one error per try.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        self.problems = list(problems) if problems else [message]
        super().__init__(message)

    @classmethod
    def of(cls, problems: list[str]) -> "SceneError":
        """The error of every problem in ``problems`` (at least one): the one itself, or a
        count and a list."""
        if len(problems) == 1:
            return cls(problems[0])
        return cls(f"{len(problems)} problems in the scene:\n" +
                   "\n".join(f"  - {p}" for p in problems), problems)
