"""UQ on a Dask scheduler in other processes: ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started here; the SROC sensitivity and robustness steps through
them give the sequential backend's numbers bit for bit. Nothing is skipped: if the
scheduler cannot start, the test fails and says why."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest

from optimise import Problem, parse_study
from optimise.app import uq_steps as steps
from tests.conftest import ROOT, study_dict
from tests.uq.test_backends import _strip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler():
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [
        subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", str(port), "--dashboard-address", ":0"],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
    ]
    worker = [
        sys.executable,
        "-m",
        "distributed.cli.dask_worker",
        addr,
        "--nthreads",
        "1",
        "--nworkers",
        "1",
        "--no-dashboard",
    ]
    try:
        from dask.distributed import Client

        t0 = time.time()
        while True:  # the scheduler must answer before the workers join
            try:
                Client(addr, timeout=2).close()
                break
            except OSError as e:
                if procs[0].poll() is not None or time.time() - t0 > 60:
                    pytest.fail(
                        f"dask scheduler did not start on {addr}: {e}; "
                        f"{procs[0].stderr.read()[-500:] if procs[0].poll() else ''}"
                    )
                time.sleep(0.5)
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    worker, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
                )
            )
        with Client(addr) as c:
            c.wait_for_workers(2, timeout=120)
        yield addr
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_sroc_uq_steps_on_a_scheduler_are_bit_identical(scheduler):
    d = study_dict("sroc")
    u = d["uncertainty"]
    u["sensitivity"] |= {"base_samples": 128, "bootstrap": 20, "design_space": False}
    u["robustness"]["samples"] = 3000
    u["backend"] |= {"chunk": 512, "scheduler": scheduler, "workers": 2}
    problem = Problem(parse_study(d, "sroc-dask.yaml"))
    designs = {"baseline": problem.study.baseline().to_array()}
    ref = [
        _strip(steps.sensitivity(problem, designs, None, "sequential", None)),
        _strip(steps.robustness(problem, designs, None, "sequential", None)),
    ]
    got = [
        _strip(steps.sensitivity(problem, designs, None, "dask", None)),
        _strip(steps.robustness(problem, designs, None, "dask", None)),
    ]
    assert got == ref
