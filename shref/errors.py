"""Exceptions shref raises for bad input.

Every error caused by the user's input is a :class:`ShrefInputError` (a ``ValueError``)
whose message names the file and the problem; the CLI turns it into exit code 2 with no
traceback.
"""

from __future__ import annotations

from os import PathLike

__all__ = ["ShrefInputError"]


class ShrefInputError(ValueError):
    """Bad input: a file that cannot be read, an option out of range, a malformed value.

    Parameters
    ----------
    message
        What is wrong and, where possible, what to do about it.
    path
        The file at fault, if any; it is prefixed to the message.
    """

    def __init__(self, message: str, path: str | PathLike | None = None):
        self.path = None if path is None else str(path)
        self.problem = message
        super().__init__(f"{self.path}: {message}" if self.path else message)
