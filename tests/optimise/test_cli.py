"""The command line's help, version and console script, and the output files' mode."""

import os
import shutil
import stat
import subprocess

import pytest

from optimise.output import write_atomic, write_json
from tests.conftest import ROOT, run_cli

SUBCOMMANDS = ["run", "sensitivity", "robustness", "calibrate", "bench", "validate", "evaluate"]


def test_top_level_help_lists_subcommands_and_exit_codes():
    p = run_cli("--help")
    assert p.returncode == 0
    for cmd in SUBCOMMANDS:
        assert cmd in p.stdout
    assert "exit status" in p.stdout and "130" in p.stdout and "example" in p.stdout
    assert "``" not in p.stdout  # no raw reST markup


@pytest.mark.parametrize("cmd", SUBCOMMANDS)
def test_every_subcommand_has_help_with_exit_codes(cmd):
    p = run_cli(cmd, "--help")
    assert p.returncode == 0, p.stderr
    assert "exit status" in p.stdout and "usage:" in p.stdout


def test_version_and_model_help():
    p = run_cli("--version")
    assert p.returncode == 0 and p.stdout.strip().split()[-1][0].isdigit()
    p = run_cli("--help", module="model")
    assert p.returncode == 0 and "Eq. 13-16" in p.stdout


def test_console_script_is_installed():
    exe = shutil.which("cjw")
    assert exe, "the console script 'cjw' is not on PATH (pip install -e . installs it)"
    p = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "optimise" in p.stdout


def test_outputs_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        a = write_atomic(tmp_path / "a.txt", "x")
        b = write_json(tmp_path / "b.json", {"x": 1})
        assert stat.S_IMODE(os.stat(a).st_mode) == 0o644
        assert stat.S_IMODE(os.stat(b).st_mode) == 0o644
        os.umask(0o077)
        c = write_atomic(tmp_path / "c.txt", b"y")
        assert stat.S_IMODE(os.stat(c).st_mode) == 0o600
    finally:
        os.umask(old)


@pytest.mark.parametrize("module", ["reports", "model"])
def test_reports_and_model_help_with_exit_codes_and_an_example(module):
    p = run_cli("--help", module=module)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"usage: python -m {module}")
    assert "exit status:" in p.stdout and "example:" in p.stdout
    assert f"  python -m {module}" in p.stdout.split("example:")[1]
    assert run_cli("--version", module=module).stdout.split()[-1][0].isdigit()


def test_reports_of_a_missing_folder_exits_2(tmp_path):
    p = run_cli(tmp_path / "nope", module="reports")
    assert p.returncode == 2 and "summary.json not found" in p.stderr
    assert "Traceback" not in p.stderr
    p = run_cli(module="reports")  # no folder: argparse's usage error
    assert p.returncode == 2 and "RESULTS_DIR" in p.stderr


def test_bench_help_lists_the_effects():
    from optimise.bench import LIBRARY, OUTSIDE

    p = run_cli("bench", "--help")
    assert p.returncode == 0
    text = " ".join(p.stdout.split())
    for e in LIBRARY + OUTSIDE:
        assert e in text, e


def test_a_closed_stdout_is_not_an_error():
    """``python -m optimise schema | head -1``: the reader goes away; no error message."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "optimise", "schema"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # the reader is gone before the first write (as head's may be)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) in (0, 141)
    assert "error" not in err.lower() and "Traceback" not in err
