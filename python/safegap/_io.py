"""File output shared by every writer of the package."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write", "atomic_write_text", "jsonable"]


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Writes ``path`` so that it appears complete or not at all.

    ``write`` receives a unique temporary path in the same folder (so the final rename stays
    on one file system and two concurrent writers never share a temporary file) and writes the
    whole content there; the temporary file then replaces ``path``. On any error it is removed
    and ``path`` is left as it was. Returns ``path``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """:func:`atomic_write` of a UTF-8 text."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def jsonable(value: Any) -> Any:
    """``value`` with what strict JSON cannot hold replaced: NaN by ``None`` (``null``), ±∞ by
    the strings ``"inf"`` and ``"-inf"``, numpy scalars by Python numbers, mapping keys by
    strings, tuples by lists (``json.dumps`` would write ``NaN``, which no JSON parser but
    Python's reads)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, np.generic):
        return jsonable(value.item())
    return value
