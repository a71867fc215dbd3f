"""Exceptions shref raises for bad input.

Every error caused by the user's input is a :class:`ShrefInputError` (a ``ValueError``)
whose message names the file and the problem; the CLI turns it into exit code 2 with no
traceback.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

__all__ = ["ShrefInputError", "read_text_file", "parse_json", "read_json_file"]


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


def read_text_file(path: str | PathLike, *, what: str = "file") -> tuple[Path, str]:
    """Read a UTF-8 text file, or raise :class:`ShrefInputError` naming it and the problem.

    Parameters
    ----------
    path
        The file to read.
    what
        What the file is, for the message (``"no such gate file"``).

    Returns
    -------
    tuple of (Path, str)
        The path as a :class:`~pathlib.Path` and the file's text.

    Raises
    ------
    ShrefInputError
        If the file is missing, a directory, unreadable or not UTF-8 text.
    """
    from . import limits

    p = Path(path)
    try:
        if p.is_file():  # size cap before reading (SHREF_MAX_JSON_BYTES, shref.limits)
            limits.check_json_bytes(p.stat().st_size, path=p)
        return p, p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ShrefInputError(f"no such {what}", p) from None
    except IsADirectoryError:
        raise ShrefInputError(f"is a directory, not a {what}", p) from None
    except UnicodeDecodeError as exc:
        raise ShrefInputError(f"cannot read {what}: not UTF-8 text ({exc.reason} at byte "
                              f"{exc.start})", p) from None
    except OSError as exc:
        raise ShrefInputError(f"cannot read {what}: {exc.strerror or exc}", p) from None


def parse_json(text: str, path: str | PathLike | None = None):
    """``json.loads`` whose every failure is a :class:`ShrefInputError` naming ``path``.

    Covers syntax errors (with the line), nesting deep enough to exhaust recursion, and
    integer literals beyond Python's digit limit.
    """
    import json

    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShrefInputError(f"invalid JSON at line {exc.lineno}: {exc.msg}", path) from None
    except RecursionError:
        raise ShrefInputError("invalid JSON: nested too deeply", path) from None
    except ValueError as exc:  # e.g. an integer literal beyond Python's digit limit
        raise ShrefInputError(f"invalid JSON: {exc}", path) from None


def read_json_file(path: str | PathLike, *, what: str = "file") -> tuple[Path, object]:
    """:func:`read_text_file` then :func:`parse_json`: the path and the parsed document."""
    p, text = read_text_file(path, what=what)
    return p, parse_json(text, p)
