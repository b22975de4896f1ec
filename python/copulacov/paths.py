"""Output paths: whether an output folder or file can be made there, and whether a folder may receive a run's
results, checked before anything runs or is written."""

from __future__ import annotations

import json
import os
from collections.abc import Collection
from pathlib import Path

__all__ = [
    "LAUNCH_NAMES",
    "RESULT_NAMES",
    "STAGING_PREFIX",
    "check_output_path",
    "check_result_folder",
    "figure_names",
    "shorten",
]

#: The files every command that writes a run's results (``copulacov run``, ``launch``, ``replay``) writes into its
#: output folder besides the figures: the summary and the record (docs/run_format.md).
RESULT_NAMES: tuple[str, ...] = ("summary.json", "run.npz")

#: What ``copulacov launch`` writes into its output folder besides RESULT_NAMES and the figures: the LCM log, the
#: team's public keys, the log as MCAP when ``--mcap`` names it run.mcap there (docs/mcap.md), the live view's
#: frames, and the logs of a failed or interrupted run.
LAUNCH_NAMES: tuple[str, ...] = ("run.lcmlog", "team.toml", "run.mcap", "view", "failed-run", "interrupted-run")
_LAUNCH_FOLDERS = ("view", "failed-run", "interrupted-run")

#: The prefix of the staging folders in which results are assembled before they are moved into place
#: (Result.save, the launcher); one is left behind only by a process that was killed.
STAGING_PREFIX = ".partial-"

# A summary.json larger than this is no copulacov summary (one of a run holds a few kilobytes).
_SUMMARY_MAX_BYTES = 16 << 20
# The keys every run's summary.json holds, in process and replayed alike.
_SUMMARY_KEYS = ("scenario", "source", "covered_fraction", "steps")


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


def _is_copulacov_summary(path: Path) -> bool:
    try:
        if path.stat().st_size > _SUMMARY_MAX_BYTES:
            return False
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(summary, dict) and all(key in summary for key in _SUMMARY_KEYS)


def figure_names() -> tuple[str, ...]:
    """The file names a run's figures may have in its output folder: ``run_record.FIGURE_FILES``, each figure in
    each format (a save removes those of an earlier run that it does not write)."""
    from copulacov.run_record import FIGURE_FILES

    return FIGURE_FILES


def check_result_folder(
    path: str | os.PathLike[str], option: str = "--out", also: Collection[str] = (), writer: str = "copulacov run"
) -> None:
    """Raises ValueError (one line naming ``option``, the folder and one file in it) unless ``path`` may receive a
    run's results: a folder that does not exist yet, is empty, or holds only what copulacov wrote there before.

    That is ``summary.json`` (a copulacov run's, as its keys show), ``run.npz``, the figures (the names of
    ``run_record.FIGURE_FILES``, each figure in any format), staging folders left by a killed process (STAGING_PREFIX),
    and the names in ``also`` (LAUNCH_NAMES for ``copulacov launch``, whose results also hold the log of the run).
    Those are replaced by the new results; anything else is someone's, and the folder is refused rather than
    mixed with it. ``writer`` names the command in the message. A ``path`` that exists but is no folder is left
    to :func:`check_output_path`.
    """
    out = Path(path)
    if not out.is_dir():
        return
    shown = shorten(str(out))
    try:
        entries = sorted(out.iterdir())
    except OSError as e:
        raise ValueError(f"{option} {shown}: cannot list the folder ({e.strerror or e})") from None
    own_files = {*RESULT_NAMES, *figure_names(), *(n for n in also if n not in _LAUNCH_FOLDERS)}
    own_folders = {n for n in also if n in _LAUNCH_FOLDERS}
    for entry in entries:
        name = entry.name
        if entry.is_dir() and (name in own_folders or name.startswith(STAGING_PREFIX)):
            continue
        if entry.is_file() and name in own_files:
            if name == "summary.json" and not _is_copulacov_summary(entry):
                raise ValueError(
                    f"{option} {shown}: holds a summary.json that is not a copulacov run's; use an empty or new folder"
                )
            continue
        if name in LAUNCH_NAMES and name not in also:
            raise ValueError(
                f"{option} {shown}: holds {name}, a copulacov launch's, which {writer} would not replace; "
                "use an empty or new folder"
            )
        raise ValueError(
            f"{option} {shown}: holds {shorten(name, 60)}, which copulacov did not write; "
            "use an empty or new folder, or move it away"
        )
