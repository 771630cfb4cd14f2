"""What the command line prints for a person: tables, --json, the designs CSV,
the study schema, -v/-q, progress bars on a terminal and plain lines elsewhere."""

import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios

import numpy as np
import pandas as pd
import pytest
import yaml

from optimise import parse_study
from optimise.yamlload import load_yaml
from tests.conftest import ROOT, STUDIES, run_cli, study_dict

LAB = STUDIES / "lab.yaml"
SROC = STUDIES / "sroc.yaml"


def _row(text: str, first: str) -> list[str]:
    """The cells (split on runs of 2+ spaces) of the table line starting with ``first``."""
    import re

    for line in text.splitlines():
        cells = re.split(r"\s{2,}", line.strip())
        if cells and cells[0] == first:
            return cells
    raise AssertionError(f"no table row {first!r} in:\n{text}")


# ----------------------------------------------------------------------------- run


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab_run")
    p = run_cli(
        "-v",
        "run",
        LAB,
        "--out",
        out,
        "--trials",
        "8",
        "--check-samples",
        "64",
        "--no-uq",
        "--no-reports",
    )
    assert p.returncode == 0, p.stderr
    return p, json.loads((out / "summary.json").read_text())


def test_run_ends_with_the_designs_beside_the_baseline(lab_run):
    p, summary = lab_run
    out = p.stdout
    tail = out[out.index("designs (study units)") :]  # the closing tables come last
    head = _row(tail, "parameter")
    assert head == ["parameter", "unit", "baseline", "optimum", "search bounds", "Table 1"]
    table1 = {
        "d_e": "[60, 90]",
        "d_i": "[30, 60]",
        "b": "[13.5, 19.5]",
        "t": "[1.5, 4.5]",
        "H": "[53, 73]",
        "eps_r": "[0, 1.5]",
    }
    units = {"d_e": "mm", "d_i": "mm", "b": "mm", "t": "mm", "H": "Shore A", "eps_r": "%"}
    for name, rng in table1.items():
        cells = _row(tail, name)
        assert cells[1] == units[name] and cells[-1] == rng, cells
        assert float(cells[2]) == pytest.approx(summary["baseline"]["design"][name], abs=1e-9)
        # the optimum rounded to 10^-4 of its Table 1 range, four significant digits
        lo, hi = (float(v) for v in rng.strip("[]").split(","))
        opt = summary["optimum"]["design"][name]
        assert float(cells[3]) == pytest.approx(opt, rel=5e-4, abs=1e-4 * (hi - lo))
    obj = _row(tail, "objective")
    assert float(obj[-2]) == pytest.approx(1.0) and float(obj[-1]) == pytest.approx(
        summary["optimum"]["objective"], rel=5e-4
    )
    for c, unit in (("f_min", "Hz"), ("f_max", "Hz"), ("lateral", "mm"), ("axial", "mm")):
        cells = _row(tail, c)
        assert cells[1] == unit
        g = summary["optimum"]["constraints"][c]["g"]
        assert cells[-1].endswith(f"(g {g:+.3f})"), cells
    f1 = summary["optimum"]["frequencies_Hz"][0]
    assert float(_row(tail, "f_min")[-1].split()[0]) == pytest.approx(f1, rel=5e-4)


def test_verbose_shows_optunas_log_and_plain_progress_lines(lab_run):
    p, _ = lab_run
    assert "A new study created" in p.stderr  # -v: Optuna's INFO log
    # not a terminal: the plain progress lines, as before (no bar, no carriage return)
    assert "  trials 8/8  " in p.stdout and "\r" not in p.stdout


def test_robust_column_when_computed():
    from optimise.app.run import design_summary
    from optimise.problem import Problem

    problem = Problem(parse_study(study_dict("lab"), "lab.yaml"))
    base = problem.study.baseline().to_array()
    other = base.copy()
    other[0] = 0.085
    lines = "\n".join(design_summary(problem, {"baseline": base, "optimum": other, "robust": base}))
    assert _row(lines, "parameter")[2:5] == ["baseline", "optimum", "robust"]
    assert _row(lines, "d_e")[2:5] == ["80", "85", "80"]


def test_quiet_prints_nothing_but_the_result(tmp_path):
    p = run_cli("bench", tmp_path / "c", "--runs", "1", "-q", timeout=300)
    assert p.returncode == 0 and p.stdout == "", p.stdout
    p = run_cli("bench", tmp_path / "d", "--runs", "1", timeout=300)
    assert p.returncode == 0 and "campaign written to" in p.stdout


def test_importing_the_package_leaves_optunas_log_level_alone():
    code = (
        "import optuna; a = optuna.logging.get_verbosity(); "
        "import optimise, optimise.app.cli, optimise.app.run, uq, model, reports; "
        "print(a, optuna.logging.get_verbosity())"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    a, b = p.stdout.split()
    assert a == b, p.stdout


def _in_a_terminal(code: str) -> str:
    """Run ``python -c code`` with stdout on a pseudo-terminal; what it wrote."""
    pid, fd = pty.fork()
    if pid == 0:  # the child: an 80-column terminal
        fcntl.ioctl(1, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
        os.chdir(ROOT)
        os.execv(sys.executable, [sys.executable, "-c", code])
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    os.waitpid(pid, 0)
    return out.decode(errors="replace")


BARS = """
import numpy as np
from optimise.app import terminal
from uq.parallel import map_chunks
rep = terminal.configure(0)
print(type(rep).__name__)
map_chunks(lambda a: a * 2, [np.arange(64.0)], chunk=4, backend_name="sequential",
           label="Sobol N=64", progress=rep)
"""


def test_progress_bar_on_a_terminal_plain_lines_on_a_pipe():
    tty = _in_a_terminal(BARS)
    assert "BarReporter" in tty
    assert "Sobol N=64" in tty and "64/64" in tty and "it/s" in tty  # a tqdm bar with rate
    assert "  Sobol N=64: 64/64 evaluations" in tty  # the task's last line stays
    p = subprocess.run([sys.executable, "-c", BARS], capture_output=True, text=True, cwd=ROOT)
    lines = p.stdout.splitlines()
    assert lines[0] == "Reporter"
    # a pipe: the lines of before, at each quarter of the chunks, no bar
    assert [ln.split(" (")[0] for ln in lines[1:]] == [
        f"  Sobol N=64: {n}/64 evaluations" for n in (16, 32, 48, 64)
    ]
    assert "it/s" not in p.stdout


def test_plain_receivers_get_the_same_lines_as_before():
    from uq.parallel import map_chunks

    got, told = [], []

    class Bar:
        def __call__(self, line):
            got.append(line)

        def advance(self, task, done, total, line):
            told.append((task, done, total))

    plain = []
    kw = {"chunk": 5, "label": "x", "backend_name": "sequential"}
    map_chunks(lambda a: a, [np.arange(40.0)], progress=plain.append, **kw)
    assert [ln.split(" (")[0] for ln in plain] == [
        f"  x: {n}/40 evaluations" for n in (10, 20, 30, 40)
    ]
    map_chunks(lambda a: a, [np.arange(40.0)], progress=Bar(), **kw)
    assert [d for _, d, _ in told] == list(range(5, 45, 5)) and not got


# ----------------------------------------------------------------------------- evaluate


def test_evaluate_prints_a_table_and_json_on_request():
    p = run_cli("evaluate", LAB, "--design", "nominal", timeout=300)
    assert p.returncode == 0, p.stderr
    assert "null" not in p.stdout and "{" not in p.stdout
    assert _row(p.stdout, "d_e")[1:] == ["mm", "80", "[60, 90]", "[60, 90]"]
    assert _row(p.stdout, "H")[1:] == ["Shore A", "73", "[53, 73]", "[53, 73]"]
    assert _row(p.stdout, "objective")[-1] == "1"
    assert _row(p.stdout, "f_min")[1:3] == ["Hz", ">= 1 Hz"]
    assert _row(p.stdout, "axial")[1:3] == ["mm", "<= 3 mm"]
    assert _row(p.stdout, "peak F_z")[1] == "N"
    q = run_cli("evaluate", LAB, "--design", "nominal", "--json", timeout=300)
    assert q.returncode == 0, q.stderr
    d = json.loads(q.stdout)
    assert d["objective"] == 1.0 and d["design"]["d_e"] == 80.0
    peak = float(_row(p.stdout, "peak F_z")[2])
    assert peak == pytest.approx(d["peak_loads"]["F_z_N"], rel=5e-4)


def test_validate_prints_the_study_resolved_in_study_units(tmp_path):
    d = study_dict("sroc")
    d["uncertainty"]["inputs"]["mass"] = {"dist": "normal", "std": "500 g"}
    d["design"]["bounds"] = {"d_e": ["70 mm", "85 mm"]}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(d))
    p = run_cli("validate", f, timeout=300)
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "null" not in out
    assert _row(out, "d_e")[1:6] == ["mm", "70", "85", "narrowed", "[60, 90]"]
    assert _row(out, "d_i")[1:6] == ["mm", "30", "60", "Table 1", "[30, 60]"]
    # uncertainty values converted to the input's unit (kg), the centre resolved
    assert _row(out, "mass")[1:] == ["kg", "normal", "mean 20 (nominal), std 0.5"]
    assert _row(out, "cm_z")[1:3] == ["mm", "normal"]
    assert _row(out, "constraints.misalignment.approach_angular")[1:] == ["2", "deg"]
    assert _row(out, "chaser.cm_offset")[1:] == ["[0, 0, -210]", "mm"]
    q = run_cli("validate", f, "--json", timeout=300)
    assert q.returncode == 0 and json.loads(q.stdout)["name"] == "sroc"


# ----------------------------------------------------------------------------- designs CSV


def test_evaluate_a_list_of_designs_from_csv(tmp_path):
    src = tmp_path / "designs.csv"
    src.write_text("name,d_e,d_i,t,H\nnominal,80,40,1.5,73\nwide,85 mm,35,2,60\n")
    out = tmp_path / "res.csv"
    p = run_cli("evaluate", LAB, "--designs", src, "-o", out, timeout=300)
    assert p.returncode == 0, p.stderr
    df = pd.read_csv(out)
    assert list(df["name"]) == ["nominal", "wide"]
    assert df.loc[0, "objective"] == pytest.approx(1.0, abs=1e-12)  # the lab baseline
    assert df.loc[1, "d_e"] == 85.0 and df.loc[1, "b"] == 16.5  # b: the nominal value
    for col in ("feasible", "g_f_min", "f_min_Hz", "g_lateral", "lateral_mm", "F_z_peak_N"):
        assert col in df.columns
    printed = run_cli("evaluate", LAB, "--designs", src, timeout=300)  # no -o: CSV on stdout
    assert printed.returncode == 0, printed.stderr
    assert printed.stdout == out.read_text()
    one = run_cli(
        "evaluate", LAB, "--design", "d_e=85mm,d_i=35mm,t=2mm,H=60", "--json", timeout=300
    )
    ref = json.loads(one.stdout)
    assert df.loc[1, "objective"] == pytest.approx(ref["objective"], rel=1e-9)
    assert df.loc[1, "g_axial"] == pytest.approx(ref["constraints"]["axial"]["g"], rel=1e-9)


@pytest.mark.parametrize(
    "text, expect",
    [
        ("d_e,d_i\n80,40\n120,40\n", ["row 2 (line 3), column d_e", "'120'", "[60, 90] mm"]),
        ("d_e,H\n80,abc\n", ["row 1 (line 2), column H", "'abc'", "[53, 73] Shore A"]),
        ("d_e,zeta\n80,1\n", ["header", "'zeta'", "unknown column"]),
        ("d_e,d_i\n60,60\n", ["row 1 (line 2), columns d_e, d_i", "d_i must be below d_e"]),
        ("d_e,eps_r\n80,3 %\n", ["column eps_r", "[0, 1.5] %"]),
    ],
)
def test_bad_design_rows_exit_2_naming_row_column_value_and_range(tmp_path, text, expect):
    src = tmp_path / "bad.csv"
    src.write_text(text)
    p = run_cli("evaluate", LAB, "--designs", src, timeout=300)
    assert p.returncode == 2, p.stdout
    assert "Traceback" not in p.stderr and str(src) in p.stderr
    for e in expect:
        assert e in p.stderr, p.stderr


# ----------------------------------------------------------------------------- schema


def test_schema_validates_the_studies():
    p = run_cli("schema", timeout=300)
    assert p.returncode == 0, p.stderr
    schema = json.loads(p.stdout)
    assert "source" not in schema["properties"] and "chaser" in schema["required"]
    try:
        import jsonschema
    except ImportError:  # the structure, then
        assert schema["$defs"]["Chaser"]["additionalProperties"] is False
        return
    jsonschema.Draft202012Validator.check_schema(schema)
    v = jsonschema.Draft202012Validator(schema)
    for f in (SROC, LAB):
        data = load_yaml(f.read_bytes(), str(f))
        errors = [e.message for e in v.iter_errors(data)]
        assert not errors, (f, errors)
    bad = study_dict("lab")
    bad["serach"] = bad.pop("search")  # a typo: refused, as the loader does
    assert list(v.iter_errors(bad))
    bad = study_dict("lab")
    bad["constraints"]["frequency"]["max_modes"] = 9  # out of range [1, 6]
    assert list(v.iter_errors(bad))
    # defaults in the file's units: the interface half-angle in deg, not rad
    half = schema["$defs"]["InterfaceCfg"]["properties"]["half_angle"]
    assert half["default"] == 50.0 and "deg" in half["description"]
