"""The staged write of a report folder: written beside its target, renamed into place.

A reader finds either the old complete report or the new complete one, never a
half-written one; an unusable report folder is found before anything is solved.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path


def stage_report_folder(folder: Path) -> Path:
    """The staging folder the report of ``folder`` is written to, made and test-written.

    The harness calls it before anything is solved too, so a report folder that is a file,
    lies under a file or cannot be written stops the run at once (OSError naming the
    path) instead of losing the report at the end. The staging folder sits beside
    the target (same file system, so the final rename is atomic) and its name says it is
    incomplete.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"report folder {folder} is a file, expected a folder or a "
                                 "new path")
    staging = folder.parent / f".{folder.name}.partial-{os.getpid()}"
    staging.mkdir(parents=True, exist_ok=True)
    probe = staging / ".write-test"
    probe.write_text("")
    probe.unlink()
    return staging


def publish_report_folder(staging: Path, folder: Path) -> None:
    """Move the finished ``staging`` folder to ``folder``, replacing an earlier report there.

    A reader finds either the old complete report or the new complete one under
    ``folder``, never a half-written one.
    """
    if folder.exists():
        previous = folder.parent / f".{folder.name}.previous-{os.getpid()}"
        folder.rename(previous)
        staging.rename(folder)
        shutil.rmtree(previous, ignore_errors=True)
    else:
        staging.rename(folder)


__all__ = ["publish_report_folder", "stage_report_folder"]
