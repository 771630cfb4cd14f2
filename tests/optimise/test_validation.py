"""Regression tests of issue 12's hostile study inputs: each is refused before any work,
with the file, the key path, the value and what is allowed (exit 2 on the command line)."""

from __future__ import annotations

import copy

import pytest

from optimise.checks import RANGES
from optimise.fields import MAX_SEED
from optimise.input_errors import StudyError
from optimise.study import parse_study
from tests.conftest import ROOT, run_cli, study_dict

NAN, INF = float("nan"), float("inf")


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value


# (edit path, value, key blamed, text in the message): the cases listed under "Why"
CASES = [
    # accepted and run to a meaningless result before
    ("constraints.annulus_min_width", "-50 mm", "constraints.annulus_min_width", "(0, 100] mm"),
    ("constraints.misalignment.approach_lateral", NAN, "", "finite"),
    ("constraints.misalignment.capture_lateral", NAN, "", "finite"),
    ("constraints.frequency.max", INF, "constraints.frequency.max", "finite"),
    ("chaser.mass", 1e300, "chaser.mass", "(0, 10000] kg"),
    ("chaser.inertia_cm", [1e300, 1e300, 1e300], "chaser.inertia_cm[0]", "(0, 10000] kg m^2"),
    ("uncertainty.inputs.mass", {"dist": "normal", "std": NAN}, "", "finite"),
    ("uncertainty.inputs.mass", {"dist": "uniform", "low": 1, "high": INF}, "", "finite"),
    ("uncertainty.inputs.mass", {"dist": "normal", "std": "inf kg"}, "", "finite"),
    # tracebacks before
    ("constraints.annulus_min_width", NAN, "constraints.annulus_min_width", "finite"),
    ("objective.weights.F_z", INF, "objective.weights.F_z", "finite"),
    ("search.seed", 2**70, "search.seed", "2**32"),
    ("search.seed", -1, "search.seed", "greater than or equal to 0"),
    ("docking.velocity", [NAN, 0, 0.012], "docking.velocity[0]", "finite"),
    ("docking.velocity", [INF, 0, 0.012], "docking.velocity[0]", "finite"),
    ("docking.velocity", [1e300, 0, 0.012], "docking.velocity[0]", "[-1000, 1000] mm/s"),
    # misleading before
    (
        "constraints.misalignment.capture_angular",
        -5,
        "constraints.misalignment.capture_angular",
        "(0, 90] deg",
    ),
    ("model.loss_factor.eta", True, "model.loss_factor.eta", "not a boolean"),
    ("constraints.frequency.min", False, "constraints.frequency.min", "not a boolean"),
    ("search.trials", True, "search.trials", "not a boolean"),
]


@pytest.mark.parametrize("path,value,key,text", CASES, ids=[f"{c[0]}={c[1]!r}" for c in CASES])
def test_hostile_study_values_are_refused_naming_the_key(path, value, key, text):
    d = study_dict("sroc")
    _set(d, path, value)
    with pytest.raises(StudyError) as e:
        parse_study(copy.deepcopy(d), file="x.yaml")
    msg = str(e.value)
    assert msg.startswith("x.yaml: ")
    assert e.value.key == (key or e.value.key) and e.value.key.startswith(path), msg
    assert text in msg, msg


@pytest.mark.parametrize(
    "velocity,rate",
    [([0, 0, 0], [0, 0, 0]), ([0, "5 mm/s", 0], [0, 0, 0]), ([0, 0, 0], ["3 deg/s", 0, 0])],
    ids=["all-zero", "only-y-velocity", "only-x-rate"],
)
def test_a_planar_docking_without_contact_velocity_is_refused(velocity, rate):
    d = study_dict("lab")
    d["docking"]["velocity"], d["docking"]["angular_rate"] = velocity, rate
    with pytest.raises(StudyError) as e:
        parse_study(d, file="x.yaml")
    assert e.value.key == "docking.velocity" and "non-zero contact velocity" in str(e.value)


def test_the_capture_envelope_is_blamed_not_the_budget():
    d = study_dict("lab")
    d["constraints"]["misalignment"]["capture_angular"] = "-5 deg"
    with pytest.raises(StudyError) as e:
        parse_study(d, file="x.yaml")
    assert e.value.key == "constraints.misalignment.capture_angular"
    assert "approach_angular" not in str(e.value)


def test_seeds_up_to_what_the_samplers_take_are_accepted():
    d = study_dict("lab")
    d["search"]["seed"] = MAX_SEED
    assert parse_study(d, file="x.yaml").search.seed == 2**32 - 1


def test_the_range_table_of_the_docs_is_ranges():
    """docs/studies.md's table under "Validation ranges" lists RANGES, row for row."""
    text = (ROOT / "docs" / "studies.md").read_text()
    section = text.split("## Validation ranges\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    want = []
    for key, (lo, hi, closed, unit, k) in RANGES.items():
        shown = f"{'[' if closed else '('}{lo * k:.6g}, {hi * k:.6g}]"
        want.append(f"| `{key.replace('[]', '[i]')}` | {shown} | {unit or '-'} |")
    assert rows == want


@pytest.mark.parametrize("key", sorted(RANGES))
def test_every_range_edge_is_enforced(key):
    """Just outside each documented range is refused naming that key; the shipped studies
    lie inside every range (they load)."""
    lo, hi, closed, unit, k = RANGES[key]
    path = key.removesuffix("[]")
    d = study_dict("sroc")
    cur = d
    for p in path.split(".")[:-1]:
        cur = cur.setdefault(p, {})
    leaf = path.split(".")[-1]
    bad = hi * 2 + 1 if hi != 0 else 1.0
    si_unit = {
        "kg": "kg",
        "kg m^2": "kg*m^2",
        "m": "m",
        "mm/s": "m/s",
        "deg/s": "rad/s",
        "mm": "m",
        "deg": "rad",
        "N": "N",
        "N m": "N*m",
        "Hz": "Hz",
    }.get(unit)
    v = f"{bad} {si_unit}" if si_unit else bad
    if key.endswith("[]"):
        base = {
            "chaser.inertia_cm": [0.278, 0.278, 0.17],
            "chaser.cm_offset": [0, 0, -0.21],
        }.get(path, [0, 0, 0])
        cur[leaf] = [v, *base[1:]]
        blamed = f"{path}[0]"
    else:
        cur[leaf] = v
        blamed = path
    with pytest.raises(StudyError) as e:
        parse_study(d, file="x.yaml")
    assert e.value.key == blamed, str(e.value)
    assert "physical and sanity range" in str(e.value)


def test_shipped_studies_are_inside_every_range():
    for name in ("lab", "sroc"):
        parse_study(study_dict(name), file=f"{name}.yaml")


def _write(tmp_path, d, name="s.yaml"):
    import yaml

    f = tmp_path / name
    f.write_text(yaml.safe_dump(d))
    return f


@pytest.mark.parametrize(
    "edit,expect",
    [
        (("constraints.annulus_min_width", "-50 mm"), "constraints.annulus_min_width"),
        (("docking.velocity", [float("nan"), 0, 0.012]), "docking.velocity[0]"),
        (("search.seed", 2**70), "search.seed"),
    ],
    ids=["annulus", "velocity-nan", "seed"],
)
def test_cli_validate_exits_2_naming_the_key(tmp_path, edit, expect):
    d = study_dict("lab")
    _set(d, *edit)
    f = _write(tmp_path, d)
    p = run_cli("validate", f, timeout=120)
    assert p.returncode == 2, p.stderr
    assert str(f) in p.stderr and expect in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize(
    "args,expect",
    [
        (["evaluate", str(ROOT / "studies" / "lab.yaml"), "--design", "H=1000"], "Table 1"),
        (["bench", "OUT", "--noise", "-1"], "--noise"),
        (["bench", "OUT", "--masses", "1,abc"], "--masses"),
        (["bench", "OUT", "--masses", "1e300"], "--masses"),
    ],
    ids=["design-outside-table1", "noise-negative", "masses-not-numbers", "masses-huge"],
)
def test_cli_arguments_are_checked(tmp_path, args, expect):
    """Refused before any kernel is compiled: on an empty numba cache a design outside
    Table 1 took 56 s to be refused (the study's kernels compiled first), now 4 s."""
    args = [str(tmp_path / "c") if a == "OUT" else a for a in args]
    cache = tmp_path / "numba-cache"
    p = run_cli(*args, timeout=120, env={"NUMBA_CACHE_DIR": str(cache)})
    assert p.returncode == 2, p.stderr
    assert expect in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not [f.name for f in cache.rglob("*.nbi")]  # nothing compiled


# ---------------------------------------------------------------- designs CSV: ragged rows


@pytest.mark.parametrize(
    "text, expect",
    [
        ("d_e,d_i\n80,40\n\n85,40,7\n", "row 3 (line 4): 3 fields, expected 2"),
        ("d_e,d_i\n80,40\n85\n", "row 2 (line 3): 1 field, expected 2"),
        ('name,d_e\n"two\nlines",80\nb,85,1\n', "row 2 (line 4): 3 fields, expected 2"),
    ],
    ids=["extra", "short", "after-a-quoted-newline"],
)
def test_a_ragged_designs_row_exits_2_naming_its_line_and_the_field_counts(
    tmp_path, cli, text, expect
):
    src = tmp_path / "designs.csv"
    src.write_text(text)
    p = cli("evaluate", ROOT / "studies" / "lab.yaml", "--designs", src, timeout=300)
    assert p.returncode == 2, p.stdout + p.stderr
    assert f"{src}: {expect} (one per column of the header" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_numbers_in_messages_are_shown_plainly():
    """numpy 2's repr (np.float64(nan)) never reaches a message; strings keep quotes."""
    import numpy as np

    from optimise.input_errors import InputFileError, plain

    e = InputFileError("f.csv", "row 1", np.float64("nan"), "a finite number")
    assert str(e) == "f.csv: row 1 = nan: a finite number"
    assert (
        plain([np.float64(0.5), np.int64(3), "mm", (np.float32(2.0),)]) == "[0.5, 3, 'mm', (2.0,)]"
    )
    assert plain(np.array([1.0, np.inf])) == "[1.0, inf]"
    assert plain({"min": np.float64(1.0)}) == "{'min': 1.0}"
