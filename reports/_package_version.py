"""The package version the reports print, from the package metadata (not from ``model``).

pyproject.toml's ``version`` is the one place it is written. Read from the installed
distribution's metadata; a checkout that was never installed (``PYTHONPATH`` pointing at
the sources) reads pyproject.toml beside the packages (the rule of ``model._version``).
"""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

__all__ = ["DISTRIBUTION", "package_version"]

#: The distribution name of pyproject.toml's ``[project] name``.
DISTRIBUTION = "compliant-joint-workbench"


def package_version() -> str:
    """The version of :data:`DISTRIBUTION`.

    Returns
    -------
    str
        The installed distribution's version; for an uninstalled checkout the ``version``
        of its pyproject.toml; ``"0+unknown"`` if neither is found.
    """
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    try:
        text = pyproject.read_text(encoding="utf-8")
    except OSError:
        return "0+unknown"
    m = re.search(r'^version\s*=\s*"([^"]+)"', text, flags=re.MULTILINE)
    return m.group(1) if m else "0+unknown"
