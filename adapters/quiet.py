"""Capturing what a framework's C++ code prints (Kratos' banner, GetFEM's CG iterations).

Such output is written to file descriptor 1 by compiled code, past ``sys.stdout``, so it
is captured at the descriptor level; stderr is left alone, so errors are still seen.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from typing import Iterator


@contextlib.contextmanager
def captured_stdout() -> Iterator[list[str]]:
    """Redirect fd 1 to a temporary file; the yielded list holds its text afterwards."""
    captured: list[str] = []
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+") as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield captured
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
            sink.seek(0)
            captured.append(sink.read())
