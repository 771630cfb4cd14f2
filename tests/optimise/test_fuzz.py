"""Fuzz the study loader (issue 12): mutated ``studies/lab.yaml`` and ``studies/sroc.yaml``.

Property: a mutated study either loads and gives a finite, non-zero baseline evaluation
(the reference of the objective), or is refused with the project's input error
(:class:`optimise.input_errors.StudyError`, exit 2 on the command line) whose key path or
message names the mutated key; never another exception. In process for speed (the one
loader, :func:`optimise.study.load_study` / ``parse_study``), a few through the
``validate`` subcommand. Budget: ``max_examples`` below keep the file under ~60 s on the
shared 2-core machine; ``deadline=None`` because one example may build a Problem (~0.1 s,
more under load) and the YAML cases write a file.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import model
from optimise.input_errors import StudyError
from optimise.problem import Problem
from optimise.study import load_study, parse_study
from tests.conftest import STUDIES, run_cli, study_dict

NAMES = ("lab", "sroc")


def _leaves(d, path=()):
    """Every (path, value) of a parsed study: mappings, lists and their elements."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(((*path, k), v))
            out.extend(_leaves(v, (*path, k)))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(((*path, i), v))
            out.extend(_leaves(v, (*path, i)))
    return out


LEAVES = {n: [p for p, _ in _leaves(study_dict(n))] for n in NAMES}

MUTATIONS = (
    "nan",
    "inf",
    "-inf",
    "negative",
    "huge",
    "tiny",
    "zero",
    "wrong-unit",
    "bad-unit",
    "longer",
    "shorter",
    "delete",
    "string",
    "bool",
    "list",
    "mapping",
    "null",
)


def _number(v):
    """The number in a value (bare or a unit string), or None."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        head = v.split(" ", 1)[0]
        try:
            return float(head)
        except ValueError:
            return None
    return None


def _with_number(v, x):
    if isinstance(v, str) and " " in v and _number(v) is not None:
        return f"{x!r} {v.split(' ', 1)[1]}"
    return x


def _mutate(value, how):
    n = _number(value)
    if how in ("nan", "inf", "-inf"):
        return _with_number(value, float(how))
    if how == "negative":
        return _with_number(value, -(n if n else 1.0))
    if how == "huge":
        return _with_number(value, 1e300)
    if how == "tiny":
        return _with_number(value, 1e-300)
    if how == "zero":
        return _with_number(value, 0.0)
    if how == "wrong-unit":
        return f"{n if n is not None else 3.0} s"
    if how == "bad-unit":
        return "3 parsecs per fortnight"
    if how == "longer":
        return [*value, value[-1]] if isinstance(value, list) and value else [value, value]
    if how == "shorter":
        return value[:-1] if isinstance(value, list) else []
    if how == "string":
        return "abc"
    if how == "bool":
        return True
    if how == "list":
        return [1, 2]
    if how == "mapping":
        return {"x": 1}
    if how == "null":
        return None
    raise AssertionError(how)


def _apply(d, path, how):
    parent = d
    for k in path[:-1]:
        parent = parent[k]
    if how == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = _mutate(parent[path[-1]], how)


def _names_the_key(err: StudyError, path) -> bool:
    named = [str(p) for p in path if isinstance(p, str)]
    msg = str(err)
    return bool(err.key or "duplicate" in msg) and (
        err.key.split(".")[0].split("[")[0] == named[0] or any(k in msg for k in named)
    )


def _check(d, path, label):
    try:
        study = parse_study(d, file="fuzz.yaml")
    except StudyError as e:
        assert str(e).startswith("fuzz.yaml"), str(e)
        assert _names_the_key(e, path), f"{label}: {e}"
        return "refused"
    # accepted: the baseline evaluation must be finite and non-zero
    try:
        p = Problem(study)
    except StudyError as e:  # found while building the problem (still exit 2)
        assert _names_the_key(e, path), f"{label}: {e}"
        return "refused"
    assert np.all(np.isfinite(p.ref)) and np.all(p.ref > 0), label
    k = model.stiffness(study.baseline().to_array(), extrapolate=True).as_array()
    assert np.all(np.isfinite(k)), label
    assert all(math.isfinite(v) for v in np.asarray(p.mass.inertia_cm).ravel()), label
    return "loaded"


@st.composite
def mutated(draw):
    name = draw(st.sampled_from(NAMES))
    path = draw(st.sampled_from(LEAVES[name]))
    how = draw(st.sampled_from(MUTATIONS))
    return name, path, how


@settings(
    max_examples=250,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(mutated())
def test_mutated_study_loads_finite_or_is_refused_naming_the_key(case):
    name, path, how = case
    d = study_dict(name)
    _apply(d, path, how)
    _check(copy.deepcopy(d), path, f"{name}: {'.'.join(map(str, path))} {how}")


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.sampled_from(NAMES), st.data())
def test_a_duplicated_key_is_refused_with_its_line(tmp_path_factory, name, data):
    lines = (STUDIES / f"{name}.yaml").read_text().splitlines()
    keyed = [
        i
        for i, line in enumerate(lines)
        if ":" in line and not line.lstrip().startswith(("#", "-")) and line.strip()
    ]
    i = data.draw(st.sampled_from(keyed))
    key = lines[i].split(":", 1)[0].strip()
    text = "\n".join([*lines[: i + 1], lines[i], *lines[i + 1 :]]) + "\n"
    f = tmp_path_factory.mktemp("dup") / f"{name}.yaml"
    f.write_text(text)
    with pytest.raises(StudyError) as e:
        load_study(f)
    assert f"duplicate key {key!r}" in str(e.value) and str(f) in str(e.value)


CLI_CASES = [
    ("lab", ("chaser", "mass"), "nan", "chaser.mass"),
    ("sroc", ("constraints", "annulus_min_width"), "negative", "constraints.annulus_min_width"),
    ("lab", ("docking", "velocity"), "longer", "docking.velocity"),
    ("sroc", ("uncertainty", "inputs", "mass", "std"), "huge", "uncertainty.inputs.mass"),
    ("sroc", ("search", "seed"), "huge", "search.seed"),
]


@pytest.mark.parametrize("name,path,how,key", CLI_CASES, ids=[c[3] + ":" + c[2] for c in CLI_CASES])
def test_cli_validate_on_mutated_studies(tmp_path, name, path, how, key):
    d = study_dict(name)
    _apply(d, path, how)
    f = tmp_path / f"{name}.yaml"
    f.write_text(yaml.safe_dump(d))
    p = run_cli("validate", f, timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    assert key in p.stderr and str(f) in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
