"""A kernel compiled in the process and the same kernel loaded from numba's cache give
bit-identical results.

Why it matters: a fresh checkout compiles the kernels in the main process while the
worker processes of the UQ backends (loky, Dask) load them from the cache the main
process has just written. With the fast-math flag ``contract`` on the coupled-block and
modal kernels, the two differed by up to 2e-13 relative, so on a cold cache the
sequential and parallel UQ steps disagreed in the last bits (CI's clean clone caught it
in tests/uq/test_backends.py and tests/uq/test_dask_scheduler.py; warm caches hid it).

Each path is evaluated in two fresh processes sharing one empty ``NUMBA_CACHE_DIR``: the
first compiles, the second loads. Their result bytes must be equal.
"""

from __future__ import annotations

from tests.conftest import run_code

_SCRIPT = r"""
import hashlib, sys
import numpy as np
import model
from model.design import BOUNDS, PARAMETERS

lo = np.array([BOUNDS[k][0] for k in PARAMETERS])
hi = np.array([BOUNDS[k][1] for k in PARAMETERS])
x = lo + (hi - lo) * np.random.default_rng(7).random((300, 6))
x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 1e-3)
on_axis = model.MassProperties.bench_mockup()
off_axis = model.MassProperties(20.0, [0.278, 0.278, 0.170], [0.005, 0.0, -0.21], "off")
h = hashlib.sha256()
for fidelity, mass in (("paper", on_axis), ("rigid-body", on_axis), ("rigid-body", off_axis)):
    r = model.simulate(x, mass, fidelity=fidelity)
    for load in ("F_z", "T_y"):
        h.update(np.ascontiguousarray(r.peak(load), float).tobytes())
        h.update(np.ascontiguousarray(r.envelope_time(load, 0.1), float).tobytes())
    h.update(np.ascontiguousarray(r.frequencies, float).tobytes())
cap = model.capture(
    "rigid", None, model.Approach(np.linspace(-0.01, 0.01, 6), np.zeros(6)),
    thrust=0.076, t_max=1.0, squeeze=False,
)
h.update(np.ascontiguousarray(cap.peak_contact_force, float).tobytes())
print(h.hexdigest())
"""


def test_cold_compiled_and_cached_kernels_agree_bit_for_bit(tmp_path):
    cache = tmp_path / "numba-cache"
    # first: compiles and writes the cache; second: loads it
    digests = [run_code(_SCRIPT, numba_cache=cache).strip() for _ in range(2)]
    assert any(cache.rglob("*.nbi")), "nothing was cached"
    assert digests[0] == digests[1]


def test_refresh_drops_a_folders_cache_when_a_listed_source_changes(tmp_path):
    from model import refresh_kernel_cache

    (tmp_path / "kern.py").write_text("A = 1\n")
    (tmp_path / "other.txt").write_text("not hashed\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    stale = cache / "kern.f-1.py311.nbi"
    stale.write_bytes(b"x")
    assert refresh_kernel_cache(tmp_path, ("*.py",)) is True  # no stamp yet
    assert not stale.exists()
    stale.write_bytes(b"x")
    assert refresh_kernel_cache(tmp_path, ("*.py",)) is False  # unchanged: kept
    assert stale.exists()
    (tmp_path / "other.txt").write_text("changed\n")
    assert refresh_kernel_cache(tmp_path, ("*.py",)) is False  # not a listed source
    (tmp_path / "kern.py").write_text("A = 2\n")
    assert refresh_kernel_cache(tmp_path, ("*.py",)) is True
    assert not stale.exists()


def test_calibration_kernel_sources_cover_what_the_kernels_read():
    """Every uq/calibrate module with a kernel, and every sibling it imports, is hashed."""
    import re
    from pathlib import Path

    from uq.calibrate import _kernel_cache as _cache

    folder = Path(_cache.__file__).parent
    kernels = {f.name for f in folder.glob("*.py") if "@njit" in f.read_text()}
    assert kernels, "no kernel found"
    needed = set(kernels)
    for name in kernels:
        needed |= {
            m + ".py"
            for m in re.findall(r"^from \.(\w+) import", (folder / name).read_text(), re.M)
        }
    assert needed <= set(_cache.SOURCES)


_KERNEL_PACKAGE = {
    "__init__.py": (
        "from pathlib import Path\n"
        "from model import refresh_kernel_cache\n"
        "refresh_kernel_cache(Path(__file__).resolve().parent, ('_*.py',))\n"
    ),
    # numba checks a cached kernel against its own file only: _k.py is unchanged when
    # _dep.py's constant changes, so without the refresh the stale kernel is loaded
    "_k.py": "from numba import njit\nfrom ._dep import C\n\n@njit(cache=True)\ndef f(x):\n"
    "    return x + C\n",
    "_dep.py": "C = 1\n",
}


def test_refresh_drops_a_stale_kernel_in_numba_cache_dir(tmp_path):
    """With ``NUMBA_CACHE_DIR`` set numba caches there, not in ``__pycache__``: a changed
    source the kernel reads is recompiled there too (the index of the old one dropped)."""
    pkg = tmp_path / "src" / "kpkg"
    pkg.mkdir(parents=True)
    for name, text in _KERNEL_PACKAGE.items():
        (pkg / name).write_text(text)
    cache = tmp_path / "numba-cache"
    code = "import sys; sys.path.insert(0, sys.argv[1]); from kpkg._k import f; print(f(1))"
    assert run_code(code, pkg.parent, numba_cache=cache).strip() == "2"
    index = list(cache.rglob("_k.f-*.nbi"))
    assert len(index) == 1, "the kernel was not cached in NUMBA_CACHE_DIR"
    assert index[0].parent.name.startswith("kpkg_")
    assert run_code(code, pkg.parent, numba_cache=cache).strip() == "2"  # loaded, kept
    (data,) = index[0].parent.glob("_k.f-*.nbc")
    stale = data.read_bytes()
    (pkg / "_dep.py").write_text("C = 5\n")  # same size: nothing numba itself would see
    assert run_code(code, pkg.parent, numba_cache=cache).strip() == "6"
    assert data.read_bytes() != stale  # the old machine code was dropped, new code cached
