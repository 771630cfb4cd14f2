"""Bad files and faults end with a clear exit, never a traceback; a bug says where its
traceback went (exit 1)."""

import pytest

from optimise import cli
from tests.conftest import ROOT, run_cli

LAB = ROOT / "studies" / "lab.yaml"


def _bad(tmp_path, name, text):
    f = tmp_path / name
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    return f


@pytest.mark.parametrize(
    "content,expect",
    [
        ("name: a\nname: b\n", "duplicate key 'name' (first at line 1)"),
        ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than 32"),
        (
            "a: &a [x,x,x,x,x,x,x,x,x,x]\n"
            + "".join(
                f"a{i}: &a{i} [" + ",".join([f"*a{i - 1 if i > 1 else ''}"] * 10) + "]\n"
                for i in range(1, 8)
            ),
            "after expanding aliases",
        ),
        (bytes(range(256)) * 8, "not UTF-8 text"),
        ("x" * (1 << 21), "at most 1048576 bytes"),
        ("name: [unclosed\n", "not valid YAML"),
    ],
    ids=["duplicate-key", "deep", "alias-bomb", "binary", "huge", "syntax"],
)
def test_hostile_yaml_is_refused_with_the_file_named(tmp_path, content, expect):
    f = _bad(tmp_path, "s.yaml", content)
    p = run_cli("validate", f, timeout=120)
    assert p.returncode == 2, p.stderr
    assert str(f) in p.stderr and expect in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize(
    "args,expect",
    [
        (["validate", "/etc"], "Is a directory"),
        (["validate", "/nonexistent/s.yaml"], "file not found"),
        (["run", str(LAB), "--out", "/etc/passwd", "--quiet"], "/etc/passwd"),
        (["run", str(LAB), "--storage", "notadb://x", "--out", "OUT", "--quiet"], "--storage"),
    ],
    ids=["folder", "missing", "out-is-a-file", "bad-storage"],
)
def test_faults_exit_2_with_a_one_line_message(tmp_path, args, expect):
    args = [str(tmp_path / "o") if a == "OUT" else a for a in args]
    p = run_cli(*args, timeout=300)
    assert p.returncode == 2, p.stderr
    assert expect in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_a_bug_exits_1_and_says_where_the_traceback_is(tmp_path, monkeypatch, capsys):
    def broken(args):
        raise RuntimeError("deliberate")

    monkeypatch.setattr(cli, "_dispatch", broken)
    rc = cli.main(["run", str(LAB), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1 and "traceback saved to" in err
    logs = list(tmp_path.glob("cjw-crash-*.txt"))
    assert len(logs) == 1 and "RuntimeError: deliberate" in logs[0].read_text()
