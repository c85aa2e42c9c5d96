"""Writing a file atomically: readers see the old content or the new, never a part."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def replace_file(target: Path, write: Callable[[Path], None]) -> None:
    """``write`` a temporary file beside ``target``, then move it into place in one ``os.replace``."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def replace_text(target: Path, text: str) -> None:
    """Atomically replace ``target``'s content with ``text`` (UTF-8)."""
    replace_file(Path(target), lambda tmp: tmp.write_text(text, encoding="utf-8"))
