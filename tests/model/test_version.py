"""One version source: pyproject.toml's ``version``, read through the package metadata."""

from __future__ import annotations

import importlib.metadata
import re

import pytest

import model
import reports._package_version
from model import _version
from tests.conftest import ROOT


def _pyproject_version() -> str:
    text = (ROOT / "pyproject.toml").read_text()
    return re.search(r'^version\s*=\s*"([^"]+)"', text, flags=re.MULTILINE).group(1)


def test_the_version_is_the_installed_distributions():
    want = importlib.metadata.version("compliant-joint-workbench")
    assert model.__version__ == want == reports._package_version.package_version()


@pytest.mark.parametrize("mod", [_version, reports._package_version])
def test_an_uninstalled_checkout_reads_pyproject(mod, monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(mod.importlib.metadata, "version", missing)
    assert mod.package_version() == _pyproject_version()
