"""No two modules of the packages share a file name (docs/architecture.md): a name says
which module it is in a traceback, a grep or an editor tab."""

from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("model", "uq", "optimise", "reports", "tests", "benchmarks")
#: the names every package may have
SHARED = {"__init__.py", "__main__.py", "conftest.py"}


def test_no_two_modules_share_a_name():
    where = defaultdict(list)
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            if f.name not in SHARED and "__pycache__" not in f.parts:
                where[f.name].append(str(f.relative_to(ROOT)))
    shared = {name: paths for name, paths in where.items() if len(paths) > 1}
    assert not shared, f"modules sharing a name: {shared}"
