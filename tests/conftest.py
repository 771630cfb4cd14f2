"""Shared helpers of the test suite: the repository root, the command line, study files."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"


def run_cli(
    *args, module: str = "optimise", cwd=ROOT, timeout: float = 600, env: dict | None = None
):
    """``python -m <module> *args`` in a subprocess (``env``: variables added to this
    process's environment); the CompletedProcess (text)."""
    return subprocess.run(
        [sys.executable, "-m", module, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=None if env is None else dict(os.environ, **env),
    )


def run_code(code: str, *args, numba_cache, env: dict | None = None, timeout: float = 900):
    """``python -c code *args`` in a fresh process on the numba cache folder ``numba_cache``
    (an empty one: the process compiles and writes it; a filled one: it loads); this
    checkout first on the path. Asserts exit 0; returns its stdout."""
    e = dict(os.environ, NUMBA_CACHE_DIR=str(numba_cache))
    e["PYTHONPATH"] = os.pathsep.join([str(ROOT), e.get("PYTHONPATH", "")])
    e |= env or {}
    p = subprocess.run(
        [sys.executable, "-c", code, *map(str, args)],
        cwd=ROOT,
        env=e,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout


def pytest_configure(config) -> None:
    """One numba cache for the whole test run: before any test (and before pytest-xdist
    starts its workers) the controlling process runs ``python -m optimise warmup``, which
    compiles every kernel group into the on-disk cache in two processes (about 25 s on a
    fresh checkout; under 2 s when the cache is warm). The workers and the command-line
    tests then load the kernels instead of each compiling them. The tests of the cold
    start itself run on empty caches of their own (``NUMBA_CACHE_DIR`` in a temporary
    folder) and are not affected. ``CJW_TEST_NO_WARMUP=1`` skips it."""
    if hasattr(config, "workerinput") or os.environ.get("CJW_TEST_NO_WARMUP"):
        return  # an xdist worker: its controller warmed the cache
    p = subprocess.run(
        [sys.executable, "-m", "optimise", "warmup"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env=dict(os.environ, CJW_NO_WARMUP=""),
    )
    if p.returncode != 0:
        raise pytest.UsageError(f"python -m optimise warmup failed:\n{p.stderr[-3000:]}")


_STUDY_CACHE: dict[str, dict] = {}


def study_dict(name: str = "sroc") -> dict:
    """A fresh, mutable copy of ``studies/<name>.yaml`` parsed as YAML."""
    if name not in _STUDY_CACHE:
        _STUDY_CACHE[name] = yaml.safe_load((STUDIES / f"{name}.yaml").read_text())
    return copy.deepcopy(_STUDY_CACHE[name])


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """The command-line runner :func:`run_cli`."""
    return run_cli


@pytest.fixture
def sroc_dict() -> dict:
    return study_dict("sroc")


@pytest.fixture
def lab_dict() -> dict:
    return study_dict("lab")
