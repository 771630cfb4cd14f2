"""Keep numba's on-disk cache consistent with the kernel sources.

numba re-checks a cached kernel against its own source file only: a kernel of
one module that inlines a function of another (``_block.block_stats`` calls
``_modal``'s peak search) keeps its stale machine code when only the callee's
module changes. On import, a hash of every kernel module (``model/_*.py``) is
compared with the one stored beside the cache; when it differs, the cached
kernels are dropped and numba compiles them afresh. Other packages with kernels
that read each other's modules call :func:`refresh` on their own folder
(``uq.calibrate``: its kernels read the effect table's constants).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

__all__ = ["refresh"]

_HERE = Path(__file__).resolve().parent


def refresh(folder: Path = _HERE, patterns: Sequence[str] = ("_*.py",)) -> bool:
    """Drop numba's cached kernels of ``folder`` if a source changed; True if it did.

    Parameters
    ----------
    folder : Path
        The package folder whose ``__pycache__`` holds the kernels' cache files.
    patterns : sequence of str
        Glob patterns of the sources hashed: every module a kernel of ``folder``
        reads or inlines from.
    """
    h = hashlib.sha256()
    for f in sorted({f for pat in patterns for f in folder.glob(pat)}):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    digest = h.hexdigest()
    cache = folder / "__pycache__"
    stamp = cache / "kernels.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        for f in cache.glob("*.nb[ic]"):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only installation: numba then cannot cache either
        pass
    return True


refresh()  # on import, before any kernel module is compiled or loaded
