"""What a run writes for other tools: ``trials.csv``, the Optuna storage in study units, the
baseline as initial point, the optional peak-load and settling-time constraints, versions and
seeds in ``summary.json``.

The CLI items run through a subprocess (reduced budgets); the search-level properties on a
small synthetic problem in process (no model, so they run in seconds).
"""

from __future__ import annotations

import importlib.metadata
import json
from dataclasses import dataclass

import numpy as np
import optuna
import pandas as pd
import pytest
import yaml

from model.design import BOUNDS, PARAMETERS
from optimise import parse_study
from optimise.app.run import seeds, versions
from optimise.input_errors import StudyError
from optimise.problem import CONSTRAINT_VALUES, Problem
from optimise.search import (
    SearchSettings,
    Space,
    StorageMismatchError,
    _seed_batch,
    optimise,
)
from tests.conftest import ROOT, run_cli

QUIET = ["--check-samples", "0", "--quiet", "--no-uq", "--no-reports"]
DESIGN_COLS = ["d_e_mm", "d_i_mm", "b_mm", "t_mm", "H_shoreA", "eps_r_pct"]
PARAMS = {"d_e_mm", "d_i_frac", "b_mm", "t_mm", "H_shoreA", "eps_r_pct"}
#: lab.yaml's limits, read off the file (not from the code).
LAB = {"f_min": 1.0, "f_max": 10.0, "stroke_mm": 3.0, "width_mm": 5.0, "lat_mm": 10.2, "deg": 4.1}


def _study(d: dict, tmp_path, name="study.yaml"):
    f = tmp_path / name
    f.write_text(yaml.safe_dump(d))
    return f


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    """lab.yaml: 8 trials, then resumed to 16 in the same folder (the table of the resumed run)."""
    out = tmp_path_factory.mktemp("lab")
    p = run_cli("run", ROOT / "studies" / "lab.yaml", "--out", out, "--trials", "8", *QUIET)
    assert p.returncode == 0, p.stderr
    first = pd.read_csv(out / "trials.csv")
    p = run_cli("run", ROOT / "studies" / "lab.yaml", "--out", out, "--trials", "16", *QUIET)
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    return out, s, pd.read_csv(out / "trials.csv"), first


def test_trials_csv_is_one_tidy_row_per_trial(lab_run):
    out, s, df, _ = lab_run
    assert len(df) == 16 == s["search"]["trials"]
    assert df["number"].tolist() == list(range(16))
    names = list(s["optimum"]["constraints"])
    head = ["number", "source", *DESIGN_COLS]
    parts = ["F_z_hat_Ns_per_m", "T_y_hat_Nms_per_m", "F_z_over_baseline", "T_y_over_baseline"]
    assert list(df.columns[: len(head) + 5]) == head + parts + ["objective"]
    for n in names:  # each g followed by the physical value it constrains
        i = df.columns.get_loc(f"g_{n}")
        want = "f_2_Hz" if n == "f_max" else CONSTRAINT_VALUES[n]
        assert df.columns[i + 1] == want, (n, list(df.columns))
    assert df.columns[-1] == "feasible"
    # the baseline (nominal) design is the first trial, in study units
    assert df["source"].iloc[0] == "initial point"
    assert (df["source"].iloc[1:] == "tpe").all()
    nominal = [80.0, 40.0, 16.5, 1.5, 73.0, 0.0]  # Table 1 nominal, mm / Shore A / %
    np.testing.assert_allclose(df[DESIGN_COLS].iloc[0].to_numpy(float), nominal, atol=1e-9)
    assert df["objective"].iloc[0] == pytest.approx(1.0, rel=1e-9)


def test_trials_csv_physical_values_carry_the_g(lab_run):
    """Each g recomputed from its physical column and lab.yaml's limit."""
    _, s, df, _ = lab_run
    r = lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)  # noqa: E731
    r(df["g_f_min"], (LAB["f_min"] - df["f_1_Hz"]) / LAB["f_min"])
    r(df["g_f_max"], (df["f_2_Hz"] - LAB["f_max"]) / LAB["f_max"])
    r(df["g_axial"], (df["axial_deflection_mm"] - LAB["stroke_mm"]) / LAB["stroke_mm"])
    r(df["annulus_width_mm"], (df["d_e_mm"] - df["d_i_mm"]) / 2)
    r(df["g_annulus"], (LAB["width_mm"] - df["annulus_width_mm"]) / LAB["width_mm"])
    tol = df.dropna(subset=["g_lateral"])
    assert len(tol) >= 1
    r(tol["g_lateral"], 1 - tol["tolerance_scale"])
    r(tol["g_angular"], 1 - tol["tolerance_scale"])
    r(tol["tolerance_lateral_mm"], tol["tolerance_scale"] * LAB["lat_mm"])
    r(tol["tolerance_tilt_deg"], tol["tolerance_scale"] * LAB["deg"])
    r(df["objective"], (df["F_z_over_baseline"] + df["T_y_over_baseline"]) / 2)
    ref = s["objective"]["reference_values"]
    r(df["F_z_hat_Ns_per_m"], df["F_z_over_baseline"] * ref["F_z_Ns_per_m"])
    r(df["T_y_hat_Nms_per_m"], df["T_y_over_baseline"] * ref["T_y_Nms_per_m"])
    g = df[[c for c in df.columns if c.startswith("g_")]]
    assert (df["feasible"] == (g <= 0).all(axis=1)).all()  # NaN (not computed): infeasible
    # the first trial is the baseline: its row agrees with the summary's description of it
    b, row = s["baseline"], df.iloc[0]
    assert row["f_1_Hz"] == pytest.approx(b["frequencies_Hz"][0], rel=1e-9)
    assert row["peak_F_z_N"] == pytest.approx(b["peak_loads"]["F_z_N"], rel=1e-9)
    assert row["t_10_T_y_s"] == pytest.approx(b["t10_s"]["T_y"], rel=1e-9)
    assert row["tolerance_lateral_mm"] == pytest.approx(
        b["misalignment_tolerance"]["lateral_mm"], rel=1e-9
    )


def test_a_resumed_run_writes_the_full_table(lab_run):
    _, _, df, first = lab_run
    assert len(first) == 8
    assert not df[DESIGN_COLS + ["objective", "f_1_Hz", "g_axial"]].isna().any().any()
    pd.testing.assert_frame_equal(df.iloc[:8].reset_index(drop=True), first)


def test_optuna_parameters_are_in_study_units(lab_run):
    out, _, df, _ = lab_run
    st = optuna.load_study(study_name="lab", storage=f"sqlite:///{out / 'optuna.db'}")
    trials = [t for t in st.trials if t.state.name == "COMPLETE"]
    assert len(trials) == 16
    si = {"d_e_mm": 1e3, "b_mm": 1e3, "t_mm": 1e3, "H_shoreA": 1.0, "eps_r_pct": 100.0}
    for t in trials:
        assert set(t.params) == PARAMS
        x = t.user_attrs["x"]
        for name, f in si.items():
            p = name.rsplit("_", 1)[0]
            d = t.distributions[name]
            assert (d.low, d.high) == pytest.approx([BOUNDS[p][0] * f, BOUNDS[p][1] * f])
            assert t.params[name] == pytest.approx(x[PARAMETERS.index(p)] * f, rel=1e-12)
        assert 0.0 <= t.params["d_i_frac"] <= 1.0
        assert df.loc[df.number == t.number, "d_i_mm"].item() == pytest.approx(x[1] * 1e3)


def test_a_unit_cube_storage_of_an_older_version_is_refused(tmp_path):
    st = optuna.create_study(study_name="lab", storage=f"sqlite:///{tmp_path / 'optuna.db'}")
    st.add_trial(
        optuna.trial.create_trial(
            params={"u_d_e": 0.5},
            distributions={"u_d_e": optuna.distributions.FloatDistribution(0.0, 1.0)},
            value=1.0,
        )
    )
    p = run_cli("run", ROOT / "studies" / "lab.yaml", "--out", tmp_path, "--trials", "8", *QUIET)
    # the folder holds results without a study marker (as an older version's): refused
    assert p.returncode == 2, p.stderr
    assert "--fresh" in p.stderr and "Traceback" not in p.stderr
    # and the search itself refuses a storage of unit-cube parameters, naming them
    s = SearchSettings(name="lab", trials=8, seed=3, polish=False, check_samples=0)
    with pytest.raises(StorageMismatchError, match="u_d_e"):
        optimise(_Quadratic(s), f"sqlite:///{tmp_path / 'optuna.db'}", progress=None)


def test_summary_records_versions_and_seeds(lab_run, sroc_dict):
    _, s, _, _ = lab_run
    v = s["versions"]
    for name in ("numpy", "scipy", "numba", "optuna", "SALib", "pandas"):
        assert v[name] == importlib.metadata.version(name)
    assert v["compliant-joint-workbench"] == s["package_version"]
    assert v["python"] == s["python"] and v == versions()
    assert s["seeds"] == {"search": 7, "optimality_check": 7, "capture": 0}
    # the robust search's sample seed: search.seed + 1 unless uncertainty.robust.seed says
    st = parse_study(sroc_dict, "sroc.yaml")
    assert seeds(st)["robust_samples"] == 20261213 + 1
    sroc_dict["uncertainty"]["robust"]["seed"] = 5
    assert seeds(parse_study(sroc_dict, "sroc.yaml"))["robust_samples"] == 5


def test_the_robust_search_uses_the_seed_it_reports(sroc_dict, tmp_path):
    from optimise.app import uq_steps as steps

    sroc_dict["uncertainty"]["robust"] |= {"seed": 5, "samples": 32, "trials": 8}
    sroc_dict["uncertainty"]["robust"]["check_samples"] = 0
    sroc_dict["search"]["polish"] = False
    st = parse_study(sroc_dict, "sroc.yaml")
    r = steps.robust_optimum(
        Problem(st), f"sqlite:///{tmp_path / 'r.db'}", progress=None, backend="sequential"
    )
    assert r.seed == 5 == seeds(st)["robust_samples"]


# ---- the search engine on a synthetic problem ------------------------------------------


@dataclass(frozen=True)
class _Ev:
    x: np.ndarray
    objective: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray

    @property
    def feasible(self):
        return np.all(self.constraints <= 0, axis=1)

    @property
    def violation(self):
        return np.clip(self.constraints, 0, None).sum(axis=1)


class _Quadratic:
    """A smooth bowl over the six design parameters, one linear constraint."""

    constraint_names = ("c",)

    def __init__(self, settings: SearchSettings):
        lo = np.array([BOUNDS[p][0] for p in PARAMETERS])
        hi = np.array([BOUNDS[p][1] for p in PARAMETERS])
        self.space = Space(lo, hi, 0.005)
        self.settings = settings
        self.lo, self.hi = lo, hi

    def evaluate(self, x, screen=None):
        x = np.atleast_2d(x)
        u = (x - self.lo) / (self.hi - self.lo)
        f = ((u - 0.3) ** 2).sum(axis=1)
        return _Ev(x, f, np.c_[f, u[:, 0]], (u[:, 2] - 0.8)[:, None])


def _old_unit_cube_search(problem: _Quadratic, n: int) -> np.ndarray:
    """The search as it was (parameters u_<name> in [0, 1]): the reference of the new one."""
    s, space = problem.settings, problem.space
    if s.sampler == "nsga2":
        sampler = optuna.samplers.NSGAIISampler(seed=s.seed, population_size=max(8, s.batch))
    else:
        sampler = optuna.samplers.TPESampler(
            seed=s.seed,
            multivariate=True,
            constant_liar=True,
            n_startup_trials=min(max(16, 2 * space.dim), n),
        )
    st = optuna.create_study(sampler=sampler, direction="minimize")
    X = []
    while len(X) < n:
        _seed_batch(sampler, s.seed, len(X))  # each batch seeded from (seed, completed)
        trials = [st.ask() for _ in range(min(s.batch, n - len(X)))]
        u = np.array([[t.suggest_float(f"u_{p}", 0.0, 1.0) for p in space.names] for t in trials])
        ev = problem.evaluate(space.to_design(u))
        for i, t in enumerate(trials):
            t.set_constraint("c", float(ev.constraints[i, 0]))
            st.tell(t, float(ev.objective[i]))
        X.extend(ev.x)
    return np.array(X)


@pytest.mark.parametrize("sampler", ["tpe", "nsga2"])
def test_study_units_sample_as_the_unit_cube_did(tmp_path, sampler):
    """Same seed, same designs: the parameters in mm are an affine map of the old cube."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    s = SearchSettings(name="q", trials=40, seed=3, sampler=sampler, polish=False, check_samples=0)
    problem = _Quadratic(s)
    res = optimise(problem, f"sqlite:///{tmp_path / 'q.db'}", progress=None)
    st = optuna.load_study(study_name="q", storage=f"sqlite:///{tmp_path / 'q.db'}")
    X = np.array([t.user_attrs["x"] for t in st.trials])
    assert res.trials == 40 and len(np.unique(X, axis=0)) > 20
    np.testing.assert_allclose(X, _old_unit_cube_search(problem, 40), rtol=1e-9, atol=0)


def _hand_front(X, ev) -> list[dict]:
    """The Pareto front as the engine computed it before Optuna's best_trials: the
    feasible trials no feasible trial dominates, sorted by F_z."""
    F, feas, front = ev.objectives, ev.feasible, []
    for i in np.flatnonzero(feas):
        dominated = np.any(np.all(F[feas] <= F[i], axis=1) & np.any(F[feas] < F[i], axis=1))
        if not dominated:
            front.append(
                {
                    "x": X[i].tolist(),
                    "F_z": float(F[i, 0]),
                    "T_y": float(F[i, 1]),
                    "objective": float(ev.objective[i]),
                }
            )
    return sorted(front, key=lambda p: p["F_z"])


class _Tradeoff(_Quadratic):
    """Two objectives (the bowl, u of d_e) and a constraint that cuts the front (u >= 0.25)."""

    def evaluate(self, x, screen=None):
        ev = super().evaluate(x, screen)
        u0 = (ev.x[:, 0] - self.lo[0]) / (self.hi[0] - self.lo[0])
        return _Ev(ev.x, ev.objective, ev.objectives, (0.25 - u0)[:, None])


def test_pareto_front_is_optunas_best_trials_and_the_hand_loops(tmp_path):
    """Pareto mode: the front (Optuna's best_trials, constraints respected) is the one the
    hand loop over the feasible trials gave, record for record; the constraint matters
    (the unconstrained front differs)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    s = SearchSettings(
        name="q",
        trials=48,
        seed=3,
        sampler="nsga2",
        multi_objective=True,
        polish=False,
        check_samples=0,
    )
    problem = _Tradeoff(s)
    url = f"sqlite:///{tmp_path / 'q.db'}"
    res = optimise(problem, url, progress=None)
    st = optuna.load_study(study_name="q", storage=url)
    X = np.array([t.user_attrs["x"] for t in st.trials if t.state.name == "COMPLETE"])
    ev = problem.evaluate(X)
    assert 1 < len(res.pareto) and (~ev.feasible).any()
    assert res.pareto == _hand_front(X, ev)
    everything = _Ev(ev.x, ev.objective, ev.objectives, np.zeros_like(ev.constraints))
    assert _hand_front(X, everything) != res.pareto


def test_initial_points_are_enqueued_once(tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    x0 = (0.080, 0.040, 0.0165, 0.0015, 73.0, 0.0)  # the nominal design, SI
    s = SearchSettings(name="q", trials=8, seed=3, polish=False, check_samples=0)
    url = f"sqlite:///{tmp_path / 'q.db'}"
    problem = _Quadratic(s.__class__(**{**s.__dict__, "initial_points": (x0,)}))
    optimise(problem, url, progress=None)
    res = optimise(problem, url, trials=16, progress=None)  # resumed: not enqueued again
    rows = res.to_pandas()
    assert (rows["source"] == "initial point").sum() == 1
    assert rows["source"].iloc[0] == "initial point" and (rows["source"].iloc[1:] == "tpe").all()
    st = optuna.load_study(study_name="q", storage=url)
    t0 = st.trials[0]
    assert t0.user_attrs["x"] == pytest.approx(list(x0), rel=1e-12)
    assert t0.params["d_e_mm"] == pytest.approx(80.0) and t0.params["H_shoreA"] == 73.0
    # without initial points the first trial is the sampler's
    res = optimise(_Quadratic(s), f"sqlite:///{tmp_path / 'p.db'}", progress=None)
    assert (res.to_pandas()["source"] == "tpe").all()


def test_the_initial_point_key(lab_dict):
    p = Problem(parse_study(lab_dict, "lab.yaml"))
    assert p.settings.initial_points == (tuple(p.study.baseline().to_array()),)
    lab_dict["search"]["initial_point"] = False
    assert Problem(parse_study(lab_dict, "lab.yaml")).settings.initial_points == ()


# ---- the optional constraints -----------------------------------------------------------


@pytest.mark.parametrize(
    "key, value, unit",
    [
        ("peak_load.F_z", "-1 N", "N"),
        ("peak_load.T_y", "inf N m", "N m"),
        ("settling_time.F_z", "0 s", "s"),
        ("settling_time.T_y", "nan s", "s"),
    ],
)
def test_peak_and_settling_limits_are_validated(lab_dict, key, value, unit):
    sec, load = key.split(".")
    lab_dict["constraints"][sec] = {load: value}
    with pytest.raises(StudyError) as e:
        parse_study(lab_dict, "lab.yaml")
    # NaN / inf are refused by the finite check, negative or zero by the limit's own range
    assert e.value.key == f"constraints.{key}"
    msg = str(e.value)
    assert f"finite and > 0 {unit}" in msg or "a finite number (not NaN or infinite)" in msg


def test_a_bad_limit_exits_2_naming_key_and_value(lab_dict, tmp_path):
    lab_dict["constraints"]["settling_time"] = {"F_z": "-2 s"}
    p = run_cli("validate", _study(lab_dict, tmp_path))
    assert p.returncode == 2
    assert "constraints.settling_time.F_z" in p.stderr and "-2 s" in p.stderr
    assert "Traceback" not in p.stderr
    lab_dict["constraints"]["settling_time"] = {"F_z": "2 kg"}
    p = run_cli("validate", _study(lab_dict, tmp_path))
    assert p.returncode == 2 and "constraints.settling_time.F_z" in p.stderr


def test_peak_and_settling_constraints_values(lab_dict):
    """At the nominal design (peak F_z 0.654 N, t_10 of T_y 1.64 s on lab)."""
    lab_dict["constraints"]["peak_load"] = {"F_z": "0.5 N", "T_y": "1 N m"}
    lab_dict["constraints"]["settling_time"] = {"T_y": "1 s"}
    p = Problem(parse_study(lab_dict, "lab.yaml"))
    assert p.constraint_names[6:] == ("peak_F_z", "peak_T_y", "t_10_T_y")
    d = p.describe(p.study.baseline().to_array())
    c = d["constraints"]
    assert c["peak_F_z"]["g"] == pytest.approx((d["peak_loads"]["F_z_N"] - 0.5) / 0.5, rel=1e-12)
    assert c["peak_T_y"]["g"] == pytest.approx(d["peak_loads"]["T_y_Nm"] - 1.0, rel=1e-12)
    assert c["t_10_T_y"]["g"] == pytest.approx(d["t10_s"]["T_y"] - 1.0, rel=1e-12)
    assert c["peak_F_z"]["g"] > 0 and c["t_10_T_y"]["g"] > 0 and not d["feasible"]
    ev = p.evaluate(p.study.baseline().to_array()[None])
    t = p.table(ev)
    assert t["peak_F_z_N"][0] == pytest.approx(d["peak_loads"]["F_z_N"], rel=1e-12)
    assert t["g_t_10_T_y"][0] == c["t_10_T_y"]["g"]


def _run_bound(d: dict, tmp_path) -> tuple[dict, pd.DataFrame]:
    tmp_path.mkdir(parents=True, exist_ok=True)
    f = _study(d, tmp_path)
    out = tmp_path / "out"
    p = run_cli("run", f, "--out", out, "--trials", "32", *QUIET)
    assert p.returncode == 0, p.stderr
    return json.loads((out / "summary.json").read_text()), pd.read_csv(out / "trials.csv")


def test_a_tight_settling_time_binds(lab_dict, tmp_path):
    """Unconstrained, lab's optimum settles in t_10(F_z) = 3.7 s (the softest corner);
    limited to 2 s, the limit binds."""
    lab_dict["constraints"]["settling_time"] = {"F_z": "2 s"}
    s, df = _run_bound(lab_dict, tmp_path)
    o = s["optimum"]
    assert o["feasible"] and "t_10_F_z" in s["active_constraints"]
    assert o["t10_s"]["F_z"] == pytest.approx(2.0, rel=1e-3)
    assert {"g_t_10_F_z", "t_10_F_z_s"} <= set(df.columns)


def test_a_peak_load_limit_constrains_the_search(lab_dict, tmp_path):
    """lab with f_min 2.5 Hz, minimising T_y alone, peak F_z limited to 0.7 N: every trial's
    g is its peak over the limit minus one, the trials above the limit are infeasible, and
    the optimum keeps to the limit.

    The limit is above the baseline's 0.654 N (the search's initial point), so a feasible
    design exists in every history; at 0.5 N, below the baseline, a 32-trial search found
    no feasible design in one history (TPE's trials 0.56-0.94 N) and the test depended on
    the history. Whether the limit is active at the optimum depends on the local optimum
    reached (0.57 N and 0.39 N unlimited on two histories), so it is not pinned."""
    lab_dict["constraints"]["frequency"]["min"] = "2.5 Hz"
    lab_dict["objective"]["weights"] = {"F_z": 0.0, "T_y": 1.0}
    lab_dict["constraints"]["peak_load"] = {"F_z": "0.7 N"}
    s, df = _run_bound(lab_dict, tmp_path)
    o = s["optimum"]
    assert o["feasible"] and o["peak_loads"]["F_z_N"] <= 0.7 * (1 + 1e-6)
    assert {"g_peak_F_z", "peak_F_z_N"} <= set(df.columns)
    # trials.csv holds 10 significant digits (%.10g): a peak of about 1 N is exact to
    # 5e-10 N, so g recomputed from it to about 1e-9 absolute
    np.testing.assert_allclose(df["g_peak_F_z"], df["peak_F_z_N"] / 0.7 - 1.0, rtol=1e-9, atol=2e-9)
    above = df["peak_F_z_N"] > 0.7
    assert above.any() and not df.loc[above, "feasible"].any()


# ---- docs/studies.md ----------------------------------------------------------------


def _doc_block(heading: str) -> str:
    text = (ROOT / "docs" / "studies.md").read_text()
    section = text.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
    return section.split("```yaml\n", 1)[1].split("```", 1)[0]


def test_the_minimal_study_of_the_docs_is_valid(tmp_path):
    d = yaml.safe_load(_doc_block("A minimal study"))
    assert set(d) == {"name", "chaser"}  # minimal: nothing else is required
    st = parse_study(d, "minimal.yaml")
    lo, hi = st.bounds()
    np.testing.assert_allclose(lo, [BOUNDS[p][0] for p in PARAMETERS])
    np.testing.assert_allclose(hi, [BOUNDS[p][1] for p in PARAMETERS])
    assert st.search.initial_point and st.chaser.cm_offset == pytest.approx([0, 0, -0.085])
    f = tmp_path / "minimal.yaml"
    f.write_text(_doc_block("A minimal study"))
    p = run_cli("validate", f, "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["chaser"]["mass"] == 2.3


def test_the_documented_mass_inertia_coupling():
    """docs/studies.md: I_j = I_j,0 f_j (m / m_0), CM unchanged by the mass."""
    from scipy import stats

    import model
    import uq

    m0, I0 = 20.0, np.array([0.278, 0.278, 0.170])
    nom = uq.Nominal(model.MassProperties(m0, I0, (0.0, 0.0, -0.21)), model.Conditions(), 0.15)
    u = uq.UncertainInputs.from_mapping(
        {"mass": stats.norm(m0, 1.0), "inertia_x": stats.uniform(0.85, 0.3)}, nom
    )
    ov = u.overrides({"mass": np.array([22.0, 18.0]), "inertia_x": np.array([1.1, 1.0])})
    got = np.diagonal(ov.mass.inertia_cm, axis1=-2, axis2=-1)
    want = I0 * np.array([[1.1, 1.0, 1.0], [1.0, 1.0, 1.0]]) * (np.array([[22.0], [18.0]]) / m0)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(ov.mass.cm, [[0, 0, -0.21]] * 2)


def test_a_trial_killed_while_suggesting_does_not_block_the_resume(tmp_path):
    """A run killed between two ``suggest_float`` calls leaves a running trial with some of
    the parameters: the resume fails it and goes on (only foreign names are refused)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = f"sqlite:///{tmp_path / 'q.db'}"
    s = SearchSettings(name="q", trials=8, seed=3, polish=False, check_samples=0)
    st = optuna.create_study(study_name="q", storage=url)
    st.ask().suggest_float("d_e_mm", 60.0, 90.0)  # left RUNNING with one parameter
    res = optimise(_Quadratic(s), url, progress=None)
    assert res.trials == 8 and res.discarded_in_flight == 1
