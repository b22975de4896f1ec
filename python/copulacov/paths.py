"""Output paths: whether an output folder or file can be made there, checked before anything runs or is written."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["check_output_path", "shorten"]


def shorten(text: str, limit: int = 80) -> str:
    """``text`` cut in the middle to at most ``limit`` characters (a path in a one-line message)."""
    return text if len(text) <= limit else text[: limit - 30] + "..." + text[-27:]


def check_output_path(path: str | os.PathLike[str], option: str = "--out", file: bool = False) -> None:
    """Raises ValueError (one line naming ``option`` and the path, shortened) unless an output folder (or with
    ``file``, an output file) can be made or written at ``path``: a file in a folder's place (a folder in a
    file's), a name too long for the file system, or an existing ancestor that is not a writable directory is
    refused."""
    out = Path(path)
    shown = shorten(str(out))
    # The nearest existing ancestor, walking down from the root (stat of a too-long name raises, not False).
    ancestor = Path(out.absolute().anchor)
    for part in out.absolute().parts[1:]:
        try:
            name_max = os.pathconf(ancestor, "PC_NAME_MAX") if ancestor.is_dir() else 255
        except (OSError, ValueError):
            name_max = 255
        if len(os.fsencode(part)) > name_max:
            raise ValueError(
                f"{option} {shown}: a name of {len(os.fsencode(part))} bytes; this file system takes at most {name_max}"
            )
        if not (ancestor / part).exists():
            break
        ancestor = ancestor / part
    if file and out.is_dir():
        raise ValueError(f"{option} {shown}: is a directory")
    if not file and out.exists() and not out.is_dir():
        raise ValueError(f"{option} {shown}: exists and is not a directory")
    if file and ancestor == out.absolute():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{option} {shown}: {shorten(str(ancestor))} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {shown}: cannot write in {shorten(str(ancestor))} (permission denied)")
