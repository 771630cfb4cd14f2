"""Keep numba's on-disk cache consistent with the kernel sources.

numba re-checks a cached kernel against its own source file only: a kernel of
one module that inlines a function of another (``_block.block_stats`` calls
``_modal``'s peak search) keeps its stale machine code when only the callee's
module changes. On import, a hash of every kernel module (``model/_*.py``) is
compared with the one stored beside the cache; when it differs, the cached
kernels are dropped and numba compiles them afresh.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["refresh"]

_HERE = Path(__file__).resolve().parent


def refresh() -> bool:
    """Drop numba's cached kernels if any kernel source changed; True if it did."""
    h = hashlib.sha256()
    for f in sorted(_HERE.glob("_*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    digest = h.hexdigest()
    cache = _HERE / "__pycache__"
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
