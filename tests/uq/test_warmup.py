"""The cold start's helper process (uq.warmup, model.warm).

Each case runs in fresh processes on an empty ``NUMBA_CACHE_DIR`` (this process has its
kernels compiled already): the helper compiles the contact kernels into the cache, the
main process then loads them instead of compiling, and gets the same bytes.
"""

from __future__ import annotations

import sys
import time

import yaml

from model import warm
from tests.conftest import run_cli, run_code, study_dict

#: One capture through the public API; prints whether run_cases was compiled here, and a
#: hash of the results.
SCRIPT = r"""
import hashlib, sys
import numpy as np
from numba.core import event
compiled = []
class L(event.Listener):
    def on_start(self, e):
        pass
    def on_end(self, e):
        compiled.append(e.data["dispatcher"].__name__)
event.register("numba:compile", L())
from uq import warmup
import model
helper = warmup.start() if sys.argv[1] == "helper" else None
if helper is not None:
    print("started", " ".join(helper.groups))
r = model.capture("compliant", None, model.Approach(np.linspace(0, 0.006, 5), 0.01, 0.0, 0.02, 0.0),
                  post_latch=False, squeeze=False)
h = hashlib.sha256()
for a in (r.captured, r.n_contacts, r.peak_contact_force, r.latch_time):
    h.update(np.ascontiguousarray(a, float).tobytes())
print("compiled", " ".join(sorted(set(compiled))))
print("hash", h.hexdigest())
if helper is not None:  # let it finish the other groups (a real run outlasts it)
    assert all(helper.wait(g) for g in helper.groups)
    helper.close()
"""


def _run(mode: str, cache, env_extra=None) -> dict[str, str]:
    env = {"CJW_NO_WARMUP": ""} | (env_extra or {})  # "" = helper on (the flag is unset)
    out = run_code(SCRIPT, mode, numba_cache=cache, env=env)
    return {ln.split(" ", 1)[0]: ln.partition(" ")[2] for ln in out.splitlines()}


def test_the_helper_compiles_the_contact_kernels_for_the_main_process(tmp_path):
    out = _run("helper", tmp_path / "cache")
    assert out["started"] == "small contact bootstrap"
    assert "run_cases" not in out["compiled"].split()  # loaded from the helper's cache
    assert "place" not in out["compiled"].split()
    # the same bytes as a process that compiles everything itself (CJW_NO_WARMUP: no helper)
    alone = _run("helper", tmp_path / "cache_alone", {"CJW_NO_WARMUP": "1"})
    assert "started" not in alone
    assert "run_cases" in alone["compiled"].split()
    assert out["hash"] == alone["hash"]
    # a warm cache starts nothing
    again = _run("helper", tmp_path / "cache")
    assert "started" not in again and again["compiled"] == ""
    assert again["hash"] == alone["hash"]


def test_a_helper_that_dies_costs_only_the_wait(tmp_path, monkeypatch):
    """A helper that exits without reporting: wait() returns False at once, no hang."""
    from uq import warmup

    monkeypatch.setattr(warmup.sys, "executable", sys.executable)
    h = warmup.Warmup(["no-such-group"])  # the helper fails on the unknown group
    t0 = time.monotonic()
    assert h.wait("no-such-group", timeout=120) is False
    assert time.monotonic() - t0 < 60
    assert h.proc.returncode not in (None, 0)


def test_wait_without_a_registration_returns_at_once():
    calls = []
    warm.register("g", lambda: calls.append(1))
    warm.wait("g")
    warm.wait("g")  # a waiter runs once
    warm.wait("other")
    assert calls == [1]


def test_a_run_that_needs_no_group_starts_nothing():
    from uq import warmup

    assert warmup.start(()) is None


def _cache_files(folder) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_warmup_command_leaves_a_run_nothing_to_compile(tmp_path):
    """``python -m optimise warmup`` (the README's set-up line) on an empty cache; then a
    whole run of the SROC study (search, check, every UQ step, capture, reports) on reduced
    budgets writes no new kernel into the cache: it compiled nothing."""
    cache = tmp_path / "cache"
    env = {"NUMBA_CACHE_DIR": str(cache), "CJW_NO_WARMUP": ""}
    p = run_cli("warmup", env=env, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "6 groups (6 compiled now)" in p.stdout, p.stdout
    before = _cache_files(cache)
    assert any("_block_cases" in f for f in before) and any("run_cases" in f for f in before)
    d = study_dict("sroc")
    d["search"] |= {"trials": 16, "check_samples": 2048}
    u = d["uncertainty"]
    u["sensitivity"] |= {"base_samples": 64, "bootstrap": 20}
    u["robustness"]["samples"] = 2000
    u["robust"] |= {"samples": 32, "trials": 8, "check_samples": 32}
    d["constraints"]["capture"] |= {"samples": 50, "search_samples": 50}
    study = tmp_path / "sroc.yaml"
    study.write_text(yaml.safe_dump(d))
    r = run_cli("run", study, "--out", tmp_path / "out", "-q", env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(_cache_files(cache) - before) == []  # names any kernel the run compiled
    again = run_cli("warmup", env=env, timeout=300)
    assert again.returncode == 0 and "(0 compiled now)" in again.stdout, again.stdout


def test_warmup_rejects_a_bad_jobs_count():
    p = run_cli("warmup", "--jobs", "0")
    assert p.returncode == 2
    assert p.stderr.strip() == "error: --jobs = 0: must be 1 or more"


def test_every_group_names_cached_numba_kernels():
    """The cache check of a group looks at numba dispatchers with an on-disk cache: a plain
    Python function there (say a kernel's wrapper) would always count as cached."""
    from uq.warmup import GROUPS

    for group, (kernels, _) in GROUPS.items():
        for k in kernels:
            path = getattr(
                getattr(getattr(k, "_cache", None), "_cache_file", None), "_index_path", None
            )
            assert path is not None, f"{group}: {k!r} is not a cached numba kernel"
