"""A corpus of bad campaigns (issue 12): each is refused before the fit, naming the file,
the key or row and what is allowed; paths are confined to the campaign folder; long
records are refused while read, with the decimation to use."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml

from optimise.bench import generate
from optimise.campaign_files import HEADER, MAX_POST_LATCH, load_campaign
from optimise.input_errors import InputFileError
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("camp") / "c"
    generate(folder, [], n_runs=2, duration=1.5, seed=2)
    return folder


def _copy(src, dst, edit=None):
    shutil.copytree(src, dst)
    meta = yaml.safe_load((dst / "campaign.yaml").read_text())
    if edit is not None:
        edit(meta)
    (dst / "campaign.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return dst


def _set(path, value):
    def edit(meta):
        d = meta
        keys = path.split(".")
        for k in keys[:-1]:
            d = d[int(k)] if isinstance(d, list) else d[k]
        d[keys[-1]] = value

    return edit


BAD = [
    ("loss_factor", True, "loss_factor", "not a boolean"),
    ("loss_factor", float("nan"), "loss_factor", "[0, 2]"),
    ("loss_factor", "0.15", "loss_factor", "[0, 2]"),
    ("chaser.mass", 1e300, "chaser.mass", "(0, 10000] kg"),
    ("chaser.mass", float("inf"), "chaser.mass", "finite"),
    ("chaser.mass", True, "chaser.mass", "boolean"),
    ("chaser.inertia_cm", [1e300, 1e300, 1e300], "chaser.inertia_cm[0]", "(0, 10000]"),
    ("chaser.cm_offset", [0, 0, float("nan")], "chaser.cm_offset[2]", "finite"),
    ("sensors.load_rate", float("nan"), "sensors.load_rate", "finite"),
    ("sensors.load_rate", -1000, "sensors.load_rate", "(0, 1e+06] Hz"),
    ("sensors.load_cell_spacing", 0, "sensors.load_cell_spacing", "(0, 10] m"),
    ("joint.d_e", float("nan"), "joint.d_e", "finite"),
    ("name", "/tmp/escaped", "name", "no path separators"),
    ("name", "../../escaped", "name", "no path separators"),
    ("name", "..", "name", "no path separators"),
    ("name", 12, "name", "letters"),
    ("runs.0.file", "/etc/passwd", "runs[0].file", "inside the campaign folder"),
    ("runs.0.file", "../run01.csv", "runs[0].file", "inside the campaign folder"),
    ("runs.0.file", ["a"], "runs[0].file", "relative to the campaign folder"),
    ("runs.0.latch_time", float("nan"), "runs[0].latch_time", "finite"),
]


@pytest.mark.parametrize("path,value,key,text", BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_campaign_values_are_refused(campaign, tmp_path, path, value, key, text):
    c = _copy(campaign, tmp_path / "c", _set(path, value))
    with pytest.raises(InputFileError) as e:
        load_campaign(c)
    assert e.value.key == key, str(e.value)
    assert text in str(e.value), str(e.value)
    assert e.value.file.endswith("campaign.yaml")


def test_a_symlink_out_of_the_folder_is_refused_unread(campaign, tmp_path):
    c = _copy(campaign, tmp_path / "c")
    (c / "run01.csv").unlink()
    (c / "run01.csv").symlink_to("/etc/passwd")
    with pytest.raises(InputFileError) as e:
        load_campaign(c)
    assert e.value.key == "runs[0].file" and "root:" not in str(e.value)


def test_duplicate_keys_in_campaign_yaml_are_refused(campaign, tmp_path):
    c = _copy(campaign, tmp_path / "c")
    text = (c / "campaign.yaml").read_text()
    (c / "campaign.yaml").write_text(text + "loss_factor: 1.5\n")
    with pytest.raises(InputFileError) as e:
        load_campaign(c)
    assert "duplicate key 'loss_factor'" in str(e.value)


def _rewrite_run(c, fn, name="run01.csv"):
    f = c / name
    a = np.genfromtxt(f, delimiter=",", skip_header=1)
    a = fn(a)
    np.savetxt(f, a, delimiter=",", header=",".join(HEADER), comments="", fmt="%.9g")


def test_all_zero_loads_are_refused_naming_the_run_file(campaign, tmp_path):
    c = _copy(campaign, tmp_path / "c")

    def zero(a):
        a[:, 1:3] = 0.0
        return a

    _rewrite_run(c, zero)
    with pytest.raises(InputFileError) as e:
        load_campaign(c)
    assert e.value.file.endswith("run01.csv") and "not all zero" in str(e.value)


def _long_run(c, rows):
    a = np.full((rows, 6), np.nan)
    a[:, 0] = np.arange(rows) / 1000.0
    a[:, 1] = 0.01 * np.sin(7.0 * a[:, 0])
    a[:, 2] = 0.01 * np.cos(7.0 * a[:, 0])
    a[::100, 3:] = 0.0
    np.savetxt(c / "run01.csv", a, delimiter=",", header=",".join(HEADER), comments="")


def test_a_record_too_long_is_refused_with_the_decimation_to_use(campaign, tmp_path):
    c = _copy(campaign, tmp_path / "c")
    rows = 3 * MAX_POST_LATCH
    _long_run(c, rows)
    with pytest.raises(InputFileError) as e:
        load_campaign(c)
    msg = str(e.value)
    assert e.value.file.endswith("run01.csv")
    assert f"at most {MAX_POST_LATCH} samples after latch" in msg
    assert "--decimate 3" in msg or "--decimate 4" in msg, msg  # about 60000 rows
    camp = load_campaign(c, decimate=4)
    r = camp.runs[0]
    assert camp.load_rate == pytest.approx(250.0)
    assert len(r.t) == rows // 4
    # block means: time and loads averaged over 4 samples, one camera frame per block
    assert r.t[1] - r.t[0] == pytest.approx(4e-3, rel=1e-9)
    assert r.t[0] == pytest.approx(1.5e-3, rel=1e-9)
    assert np.isfinite(r.pose[::25, 0]).all() and np.isnan(r.pose[1:25, 0]).all()


@pytest.mark.parametrize("n", [0, -1, 101])
def test_decimate_out_of_range_is_refused(campaign, n):
    with pytest.raises(InputFileError) as e:
        load_campaign(campaign, decimate=n)
    assert e.value.key == "--decimate"


# ---------------------------------------------------------------- the command line


@pytest.mark.parametrize(
    "case,expect",
    [
        ("abs-name", "name"),
        ("etc-passwd", "the file was not read"),
        ("binary-yaml", "not UTF-8 text"),
        ("run-is-a-folder", "is not a regular file"),
        ("zero-loads", "not all zero"),
        ("huge-mass", "chaser.mass"),
        ("loss-factor-true", "not a boolean"),
    ],
)
def test_cli_refuses_bad_campaigns_with_exit_2(campaign, tmp_path, case, expect):
    edits = {
        "abs-name": _set("name", str(tmp_path / "escaped")),
        "etc-passwd": _set("runs.0.file", "/etc/passwd"),
        "huge-mass": _set("chaser.mass", 1e300),
        "loss-factor-true": _set("loss_factor", True),
    }
    c = _copy(campaign, tmp_path / "c", edits.get(case))
    if case == "binary-yaml":
        (c / "campaign.yaml").write_bytes(bytes(range(256)) * 4)
    elif case == "run-is-a-folder":
        (c / "run01.csv").unlink()
        (c / "run01.csv").mkdir()
    elif case == "zero-loads":
        _rewrite_run(c, lambda a: np.hstack([a[:, :1], 0 * a[:, 1:3], a[:, 3:]]))
    p = run_cli("calibrate", c, cwd=tmp_path, timeout=300)
    assert p.returncode == 2, p.stdout + p.stderr
    assert expect in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "root:" not in p.stderr  # a system file is never echoed
    assert not (tmp_path / "escaped").exists()
    assert not (tmp_path / "results").exists()  # refused before anything is written


@pytest.mark.parametrize("case", ["50-rows", "huge-noise"])
def test_cli_degenerate_data_ends_cleanly(campaign, tmp_path, case):
    """A 50-row run or bench noise far above the signal: a result or exit 2, never a
    traceback."""
    if case == "50-rows":
        c = _copy(
            campaign, tmp_path / "c", lambda m: [r.update(latch_time=0.02) for r in m["runs"]]
        )
        for f in ("run01.csv", "run02.csv"):
            lines = (c / f).read_text().splitlines()
            (c / f).write_text("\n".join(lines[:51]) + "\n")
    else:
        c = tmp_path / "c"
        generate(c, [], n_runs=2, duration=1.5, seed=2, noise=1e3)
    p = run_cli("calibrate", c, "--out", tmp_path / "o", "--time-budget", "5", timeout=300)
    assert p.returncode in (0, 2), p.stdout + p.stderr
    assert "Traceback" not in p.stderr and "internal error" not in p.stderr
    if p.returncode == 0:
        assert "error before:" in p.stdout
    else:
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_sigint_during_calibrate_says_nothing_was_written(tmp_path):
    """SIGINT while the selection runs: exit 130, nothing written. The campaign (six runs
    x 3 s with a CM shift to select) takes over 10 s, so the signal lands mid-fit on any
    machine; a clean two-run campaign could finish before the signal on a fast one."""
    import signal
    import subprocess
    import sys
    import time

    from tests.conftest import ROOT

    campaign = tmp_path / "c"
    generate(campaign, ["cm_offset_coupling"], n_runs=6, duration=3.0, seed=3)
    out = tmp_path / "o"
    log = tmp_path / "log"
    p = subprocess.Popen(
        [sys.executable, "-m", "optimise", "calibrate", str(campaign), "--out", str(out)],
        stdout=log.open("w"),
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    t0 = time.monotonic()
    while "calibrating" not in log.read_text() and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    assert p.poll() is None, "the calibration ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=300)[1]
    assert p.returncode == 130, err
    assert "nothing of this run was written" in err and "no resume" in err
    assert "finished trials" not in err
    assert not (out / "calibration.json").exists()


# ---------------------------------------------------------------- ragged rows, NaN shown plainly


@pytest.mark.parametrize("edit,found", [("extra", 7), ("short", 5)])
def test_a_ragged_run_row_exits_2_naming_its_line_and_the_field_counts(
    campaign, tmp_path, cli, edit, found
):
    """A run-file row with more cells than the header (read silently before) or fewer is
    refused: the file, the line as a person counts it, the fields found and expected."""
    c = _copy(campaign, tmp_path / "c")
    f = c / "run01.csv"
    lines = f.read_text().splitlines()
    lines[4] = lines[4] + ",0.5" if edit == "extra" else lines[4].rsplit(",", 1)[0]
    f.write_text("\n".join(lines) + "\n")
    p = cli("calibrate", c, cwd=tmp_path, timeout=300)
    assert p.returncode == 2, p.stdout + p.stderr
    assert f"{f.resolve()}: line 5: {found} fields, expected 6" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_a_nan_in_a_run_file_is_shown_as_nan(campaign, tmp_path, cli):
    """The value in the message is the number as written (nan), not numpy's repr."""
    c = _copy(campaign, tmp_path / "c")
    f = c / "run01.csv"
    lines = f.read_text().splitlines()
    lines[4] = "nan," + lines[4].split(",", 1)[1]
    f.write_text("\n".join(lines) + "\n")
    p = cli("calibrate", c, cwd=tmp_path, timeout=300)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "row 5, column t_s = nan: a finite number" in p.stderr, p.stderr
    assert "np.float64" not in p.stderr
