"""The full run with UQ and reports, on a reduced copy of studies/sroc.yaml, and
the reports checked in a real headless browser (Debian's chromium)."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from tests.conftest import run_cli, study_dict

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: What a fresh machine without a browser is told (the README says the same).
CHROMIUM_MISSING = (
    "the report tests need a Chromium browser: none found (no 'chromium' on PATH, "
    f"no {CHROMIUM}); on Debian: apt-get install chromium"
)
PAGES = ("index", "optimisation", "sensitivity", "robustness", "transient", "capture")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sroc_uq")
    d = study_dict("sroc")
    d["search"] |= {"trials": 48, "check_samples": 16384}
    u = d["uncertainty"]
    u["sensitivity"] |= {"base_samples": 512, "bootstrap": 50}
    u["robustness"]["samples"] = 20000
    u["robust"] |= {"samples": 64, "trials": 24, "check_samples": 64}
    d["constraints"]["capture"] |= {"samples": 200, "search_samples": 100}
    study = tmp / "sroc.yaml"
    study.write_text(yaml.safe_dump(d))
    out = tmp / "out"
    p = run_cli("run", study, "--out", out, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "reports:" in p.stdout
    # the run ends with the designs: baseline, optimum and the robust optimum it searched
    head = p.stdout.split("designs (study units)")[1].splitlines()[1].split()
    assert head[:5] == ["parameter", "unit", "baseline", "optimum", "robust"], head
    return out


def test_optimum_p95_below_nominal_p95(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    p95 = s["uq"]["robustness"]["P95_objective"]
    assert p95["optimum"] < p95["baseline"]
    # the robust optimum is listed beside the deterministic one
    assert "robust" in p95 and s["uq"]["robust_optimum"]["design"]["design_si"]
    # the robust optimum trades P95 load for a much lower violation probability
    viol = s["uq"]["robustness"]["violation_probability"]
    assert viol["robust"]["probability"] < viol["optimum"]["probability"]
    assert s["uq"]["robust_optimum"]["feasible"]
    for load in ("P95_F_z_hat", "P95_T_y_hat"):
        assert s["uq"]["robustness"][load]["optimum"] < s["uq"]["robustness"][load]["baseline"]


def test_capture_constraints_reported_with_why_and_wilson(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    b = s["capture"]["binds_at_optimum"]
    assert "x the approach budget" in b["why"] and "P(capture) of the optimum" in b["why"]
    rc = s["capture"]["robust_constraint"]
    assert rc == s["uq"]["robust_optimum"]["capture"] and rc["constraint"] == "capture_probability"
    lo, hi = rc["interval"]
    assert lo <= rc["probability"] <= hi and rc["samples"] == 200
    # common random numbers: the search constraint's count is the capture step's count
    assert s["capture"]["designs"]["robust"]["p_capture"] == rc["probability"]
    assert rc["meets_min_probability"] == (rc["probability"] >= rc["min_probability"])
    html = (run_dir / "capture.html").read_text()
    assert "Why: the capture tolerance constraint" in html
    assert "Robust optimum, P(capture)" in html


def test_sensitivity_and_robustness_files(run_dir):
    sens = json.loads((run_dir / "sensitivity.json").read_text())
    assert sens["design_space"]["convergence"]["2N"] == 1024
    assert set(sens["inputs"]) == {"baseline", "optimum"}
    rob = json.loads((run_dir / "robustness.json").read_text())
    assert rob["designs"]["baseline"]["samples"] == 20000
    assert "optimum - baseline" in rob["paired"]


def _browse(folder: Path, pages) -> tuple[dict, list, list]:
    """Open pages in headless chromium: plot counts, JS errors, non-file requests."""
    if not Path(CHROMIUM).exists():
        pytest.fail(CHROMIUM_MISSING)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        pg = browser.new_page(viewport={"width": 1280, "height": 900})
        errors, remote = [], []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        pg.on("request", lambda r: remote.append(r.url) if not r.url.startswith("file:") else None)
        counts = {}
        for page in pages:
            pg.goto((folder / f"{page}.html").as_uri())
            pg.wait_for_load_state("load")
            n = pg.evaluate("document.querySelectorAll('.plot').length")
            drawn = pg.evaluate(
                "Array.from(document.querySelectorAll('.plot'))"
                ".filter(e => e.querySelector('svg.main-svg')).length"
            )
            counts[page] = (n, drawn)
            pg.screenshot(path=str(folder / f"screenshot-{page}.png"), full_page=True)
        browser.close()
    return counts, errors, remote


def test_reports_render_offline_in_chromium(run_dir):
    import re

    for page in PAGES:  # every script and stylesheet is local
        html = (run_dir / f"{page}.html").read_text()
        srcs = re.findall(r"<(?:script|link)[^>]*(?:src|href)=\"([^\"]+)\"", html)
        assert srcs == ["plotly.min.js"], (page, srcs)
    assert (run_dir / "plotly.min.js").stat().st_size > 1_000_000
    counts, errors, remote = _browse(run_dir, PAGES)
    assert not errors, errors
    assert not remote, remote
    for page, (n, drawn) in counts.items():
        assert n == drawn, (page, n, drawn)
    assert counts["optimisation"][0] >= 2 and counts["sensitivity"][0] >= 6
    assert counts["robustness"][0] == 6 and counts["transient"][0] == 4
    # capture: 3 maps (captured, contacts, peak force) x baseline and optimum, and the two
    # Fig. 10 cases (load cells, tip path)
    assert counts["capture"][0] == 2 * 3 + 2 * 2
    html = (run_dir / "capture.html").read_text()
    assert "lateral offset at first contact [mm]" in html and "tilt at first contact [deg]" in html
    idx = (run_dir / "index.html").read_text()
    assert "P(capture)" in idx and "Wilson" in idx
    # axes carry quantity and unit
    html = (run_dir / "transient.html").read_text()
    assert "time after latch [s]" in html and "F_z [N]" in html


def test_calibration_report_renders(tmp_path):
    from optimise.app.calibrate_job import run_calibration
    from optimise.bench import generate

    generate(tmp_path / "c", ["bias_load", "cm_offset_coupling"], n_runs=3, duration=1.5, seed=2)
    run_calibration(tmp_path / "c", tmp_path / "out", progress=None)
    counts, errors, remote = _browse(tmp_path / "out", ["calibration"])
    assert not errors and not remote, (errors, remote)
    n, drawn = counts["calibration"]
    # measured vs simulated per run and channel, two spectra, the CM shift's profile
    assert n == drawn == 3 * 2 + 2 + 1
    html = (tmp_path / "out" / "calibration.html").read_text()
    assert "bias_F_z" in html and "normalised RMS" in html
    assert "Profile likelihood of delta_cm_z" in html and "delta_cm_z [mm]" in html


def test_reports_command_rerenders(run_dir, tmp_path):
    (run_dir / "index.html").unlink()
    p = run_cli(run_dir, module="reports")
    assert p.returncode == 0, p.stderr
    assert (run_dir / "index.html").exists()
    p = run_cli(tmp_path / "nothing", module="reports")
    assert p.returncode == 2 and "summary.json" in p.stderr and "Traceback" not in p.stderr


def test_without_chromium_the_failure_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setattr(sys.modules[__name__], "CHROMIUM", "/nonexistent/chromium")
    with pytest.raises(pytest.fail.Exception) as e:
        _browse(Path("."), [])
    assert "Chromium" in str(e.value) and "on Debian: apt-get install chromium" in str(e.value)
    # the README says the same beside the test command
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    i = readme.index('python -m pip install -e ".[test]" && python -m pytest -q')
    assert "apt-get install chromium" in readme[i - 800 : i]
