"""The backend a UQ step really used is recorded; a requested backend that is missing is
an error (exit 2 on the command line), never a silent fallback (issue 12)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from uq.parallel import BackendUnavailableError, backend, map_chunks, record_backends
from uq.uq_errors import UQError


def _double(a):
    return 2 * a


def test_a_single_chunk_is_recorded_as_run_in_process():
    with record_backends() as rec:
        out = map_chunks(_double, [np.arange(10.0)], chunk=100, backend_name="loky")
    assert np.concatenate(out).tolist() == (2 * np.arange(10.0)).tolist()
    assert rec.used() == [{"name": "sequential", "workers": 1}]


def test_several_chunks_are_recorded_on_the_requested_backend():
    rec = record_backends()
    out = map_chunks(_double, [np.arange(1000.0)], chunk=300, backend_name="loky", workers=2)
    assert np.concatenate(out).tolist() == (2 * np.arange(1000.0)).tolist()
    assert rec.stop() == [{"name": "loky", "workers": 2}]
    map_chunks(_double, [np.arange(10.0)], chunk=100)  # after stop: not recorded
    assert rec.used() == [{"name": "loky", "workers": 2}]


def test_a_missing_dask_is_an_error_not_a_fallback(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import raises ImportError
    with pytest.raises(BackendUnavailableError, match="'dask': not installed") as e:
        map_chunks(_double, [np.arange(1000.0)], chunk=300, backend_name="dask")
    assert isinstance(e.value, UQError)


@pytest.mark.parametrize("name", ["ray", "threads"])
def test_a_backend_not_offered_is_refused(name):
    with pytest.raises(BackendUnavailableError, match="allowed: loky, sequential, dask"):
        with backend(name, 2):
            pass


@pytest.mark.parametrize("samples,used", [(1000, "sequential"), (5000, "loky")])
def test_the_robustness_record_names_the_backend_really_used(samples, used):
    """Requested loky: one chunk (1000 samples, chunk 4096) runs in process and says so."""
    from optimise import Problem
    from optimise.app import uq_steps as steps
    from tests.uq.test_robustness import uq_study

    s = uq_study(mass={"dist": "normal", "std": "1 kg"})
    s = s.model_copy(
        update={
            "uncertainty": s.uncertainty.model_copy(
                update={
                    "robustness": s.uncertainty.robustness.model_copy(update={"samples": samples})
                }
            )
        }
    )
    rob = steps.robustness(Problem(s), {"baseline": s.baseline().to_array()}, None, "loky", None)
    assert rob["backend"]["backend_name"] == "loky"  # what was asked
    assert [u["name"] for u in rob["backend"]["used"]] == [used]  # what ran
