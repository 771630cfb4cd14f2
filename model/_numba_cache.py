"""Keep numba's on-disk cache consistent with the kernel sources.

numba re-checks a cached kernel against its own source file only: a kernel of
one module that inlines a function of another (``_block.block_stats`` calls
``_modal``'s peak search) keeps its stale machine code when only the callee's
module changes. On import, a hash of every kernel module (``model/_*.py``) is
compared with the one stored in each cache folder (``__pycache__`` and, with
``NUMBA_CACHE_DIR`` set, numba's folder for the package there); where it differs,
the cached kernels are dropped and numba compiles them afresh. Other packages with kernels
that read each other's modules call :func:`refresh` on their own folder
(``uq.calibrate``: its kernels read the effect table's constants).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["cache_folders", "refresh"]

_HERE = Path(__file__).resolve().parent


def cache_folders(folder: Path = _HERE) -> list[Path]:
    """Where numba caches the kernels of ``folder``'s modules.

    ``__pycache__`` beside the sources and, when ``NUMBA_CACHE_DIR`` is set (which numba
    then uses first), its mirror of the folder there: numba's ``UserProvidedCacheLocator``
    names it ``<folder name>_<sha1 of the folder's absolute path>``
    (``numba.core.caching._CacheLocator.get_suitable_cache_subpath``).

    Parameters
    ----------
    folder : Path
        A package folder with kernel modules.

    Returns
    -------
    list of Path
        The cache folders (they need not exist).
    """
    out = [folder / "__pycache__"]
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        for d in dict.fromkeys((os.path.abspath(folder), str(Path(folder).resolve()))):
            sub = f"{os.path.basename(d)}_{hashlib.sha1(d.encode()).hexdigest()}"
            out.append(Path(root) / sub)
    return out


def refresh(folder: Path = _HERE, patterns: Sequence[str] = ("_*.py",)) -> bool:
    """Drop numba's cached kernels of ``folder`` if a source changed; True if it did.

    Each cache folder of :func:`cache_folders` (``__pycache__`` and, with
    ``NUMBA_CACHE_DIR`` set, numba's folder for ``folder`` there) keeps the hash of the
    sources its kernels were compiled from; a folder whose hash differs loses its index
    and data files (``*.nbi``, ``*.nbc``).

    Parameters
    ----------
    folder : Path
        The package folder whose kernels' cache files are checked.
    patterns : sequence of str
        Glob patterns of the sources hashed: every module a kernel of ``folder``
        reads or inlines from.

    Returns
    -------
    bool
        True if a cache folder's files were dropped (or it had no hash yet).
    """
    h = hashlib.sha256()
    for f in sorted({f for pat in patterns for f in folder.glob(pat)}):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    digest = h.hexdigest()
    dropped = False
    for cache in cache_folders(folder):
        stamp = cache / "kernels.sha256"
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass
        dropped = True
        try:
            for f in cache.glob("*.nb[ic]"):
                f.unlink(missing_ok=True)
            cache.mkdir(parents=True, exist_ok=True)
            stamp.write_text(digest)
        except OSError:  # a read-only installation: numba then cannot cache either
            pass
    return dropped


refresh()  # on import, before any kernel module is compiled or loaded
