"""What a user's list of maps means: files, folders, cube-face sets and built-in specs.

:func:`expand_maps` is the one rule every command uses (``shref sweep``, ``shref
recommend``, folder checks of ``shref gate``) to turn what a user names into one map spec
per environment map, in a stable order:

* a file (``.exr``, ``.hdr``, ``.rgbe``, ``.pfm``) is one map, by its absolute path;
* a folder is searched recursively; inside one directory, six files whose names differ
  only by a cube-face word of one naming of :data:`~shref.envmap.read_cube.FACE_NAMINGS`
  (``sky_px.hdr`` ... ``sky_nz.hdr``) are one cube map, the pattern ``sky_{face}.hdr``
  (as :func:`shref.envmap.load_envmap` reads it); every other image file is one map;
  hidden files (``.name``) and other suffixes are skipped;
* ``builtin:NAME[?k=v&...]`` specs and ``{face}`` patterns are kept as given;
* a map reached twice (a file named twice, through a symlink, or a folder's link back up
  such as ``ln -s . lib/loop``) is one map: specs are de-duplicated by resolved path (the
  first spelling kept), and each real folder is searched once;
* a file name that is not valid UTF-8 is refused (it could not be stored or shown);
* an image name that is not a regular file (a FIFO, device or socket named ``*.exr``) is
  refused before anything opens it (opening a FIFO blocks until a writer comes).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

from ..errors import ShrefInputError
from .imageio import IMAGE_SUFFIXES
from .load import BUILTIN_PREFIX
from .read_cube import FACE_NAMINGS

__all__ = ["expand_maps"]

_FACE_WORD = re.compile(r"^(?P<prefix>.*?)(?P<sep>[_\-.]?)(?P<word>[A-Za-z]+)$")


def _is_spec(spec: str) -> bool:
    return spec.startswith(BUILTIN_PREFIX) or "{face}" in spec


def _group_cube_faces(files: list[Path]) -> list[Path | str]:
    """The files of one directory, with complete six-face sets replaced by their pattern."""
    by_stem: dict[tuple, dict[str, Path]] = {}
    for f in files:
        m = _FACE_WORD.match(f.stem)
        if m is None:
            continue
        by_stem.setdefault((m["prefix"], m["sep"], f.suffix), {})[m["word"]] = f
    grouped: dict[Path, str] = {}
    for (prefix, sep, suffix), words in by_stem.items():
        for naming in FACE_NAMINGS.values():
            if all(w in words for w in naming):
                pattern = str(files[0].parent / f"{prefix}{sep}{{face}}{suffix}")
                for w in naming:
                    grouped[words[w]] = pattern
                break
    out: dict[Path | str, None] = {}  # ordered set
    for f in files:
        out.setdefault(grouped.get(f, f), None)
    return list(out)


def _check_name(path: str) -> str:
    """A path whose name is not valid UTF-8 cannot be stored or shown; refused by name."""
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(path).decode("utf-8", errors="backslashreplace")
        raise ShrefInputError("file name is not valid UTF-8; rename it", shown) from None
    return path


def _check_regular(path: Path) -> None:
    """Refuse an image name that is not a regular file (``stat`` only: never opened; a
    broken link is left to the reader, which names it missing)."""
    if path.exists() and not path.is_file():
        raise ShrefInputError("is not a regular file (a FIFO, device or socket); a map is "
                              "an image file", _check_name(str(path)))


def _scan(folder: Path) -> list[str]:
    """Image files under ``folder``, links followed, each real folder visited once (a link
    back up, ``ln -s . lib/loop``, is not a second copy of the library)."""
    out: list[str] = []
    seen: set[tuple[int, int]] = set()
    for root, dirs, names in os.walk(folder, followlinks=True):
        try:
            st = os.stat(root)
        except OSError:
            dirs[:] = []
            continue
        if (st.st_dev, st.st_ino) in seen:
            dirs[:] = []
            continue
        seen.add((st.st_dev, st.st_ino))
        dirs.sort()
        files = sorted(Path(root) / n for n in names
                       if Path(n).suffix.lower() in IMAGE_SUFFIXES and not n.startswith("."))
        for f in files:
            _check_regular(f)
        out += [_check_name(str(f)) for f in _group_cube_faces(files)]
    return out


def _identity(spec: str) -> str:
    """What makes two specs one map: the resolved path (built-in specs: the spec)."""
    if spec.startswith(BUILTIN_PREFIX):
        return spec
    p = Path(spec)
    return str(Path(os.path.realpath(p.parent)) / p.name) if "{face}" in spec else (
        os.path.realpath(p))


def expand_maps(specs: Iterable[str]) -> list[str]:
    """One spec per map (module docstring), duplicates dropped, in the order given.

    Raises
    ------
    ShrefInputError
        A path that does not exist, a folder without maps, or no maps at all; a name that
        is not valid UTF-8 or not a regular file.
    """
    out: dict[str, str] = {}  # resolved path -> first spelling; a library may hold 10^4 maps
    for spec in specs:
        spec = str(spec)
        if _is_spec(spec):
            found = [spec if spec.startswith(BUILTIN_PREFIX) else str(Path(spec).absolute())]
        else:
            p = Path(spec).expanduser()
            if p.is_dir():
                found = _scan(p.absolute())
                if not found:
                    raise ShrefInputError(
                        f"folder holds no maps ({', '.join(IMAGE_SUFFIXES)}, searched "
                        "recursively)", p)
            elif p.is_file():
                found = [_check_name(str(p.absolute()))]
            elif p.exists():
                _check_regular(p)
            else:
                raise ShrefInputError("no such map file or folder", p)
        for f in found:
            out.setdefault(_identity(f), f)
    if not out:
        raise ShrefInputError("no maps given: name map files, folders or builtin: specs")
    return list(out.values())
