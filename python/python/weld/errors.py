"""Weld's exceptions.

Bad options and values are ``ValueError``; files that cannot be read or written are
``OSError``; errors in scene files are :class:`SceneError`.
"""

from typing import Optional


class SceneError(ValueError):
    """An error in a scene: a scene file's syntax or content, or a built-in scene's name.

    Attributes:
        file: the scene file (or the included file) the error is in; ``None`` where the
            error is not in a file.
        line: 1-based line of the error (0 where unknown).
        column: 1-based column of the error (0 where unknown).
        message: what is wrong, without the location.
    """

    def __init__(
        self,
        text: str,
        file: Optional[str] = None,
        line: int = 0,
        column: int = 0,
        message: Optional[str] = None,
    ) -> None:
        super().__init__(text)
        self.file = file
        self.line = line
        self.column = column
        self.message = text if message is None else message
