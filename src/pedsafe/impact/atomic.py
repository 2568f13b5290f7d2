"""Atomic file writes: a file appears complete under its name or not at all.

Used by every writer of the impact outputs (:mod:`pedsafe.impact.output`, the animation of
:mod:`pedsafe.impact.animation`), so a killed run never leaves a half-written file.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write"]


def atomic_write(path, write: Callable[[Path], None]) -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills a temporary file beside it, then rename.

    The temporary name keeps the suffix of ``path`` (writers such as Pillow pick the format
    from it). If ``write`` raises, the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
