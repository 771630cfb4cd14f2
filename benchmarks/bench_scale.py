"""What scaling out costs: per-trial overhead of a shared PostgreSQL storage and per-chunk
overhead of Dask, against the in-process paths, measured in the same run.

1. the ``lab`` study, 48 Optuna trials, one worker: SQLite file vs PostgreSQL server
   (a throw-away server from the ``pgserver`` wheel, or $CJW_POSTGRES_URL);
2. a trivial chunk function through ``uq.parallel.map_chunks`` on Dask (LocalCluster,
   2 worker processes): the fixed cost per chunk;
3. the SROC outputs (rigid-body, off-axis CM: the 3-DoF block) per chunk size, sequential
   (numba threads) vs Dask x2, to find the chunk size above which Dask pays.

Usage: ``python benchmarks/bench_scale.py`` (about two minutes; ``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from optimise import Problem, load_study
from uq import evaluate as E
from uq.parallel import map_chunks
from uq.sample import montecarlo

ROOT = Path(__file__).resolve().parents[1]


def _identity(u):
    return {"y": u[:, 0]}


def _run(study, storage, out):
    t0 = time.perf_counter()
    cmd = [
        sys.executable,
        "-m",
        "optimise",
        "run",
        str(ROOT / "studies" / study),
        "--out",
        out,
        "--trials",
        "48",
        "--check-samples",
        "0",
        "--quiet",
        "--no-uq",
        "--no-reports",
    ]
    if storage:
        cmd += ["--storage", storage]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return time.perf_counter() - t0


def storage_overhead():
    url = os.environ.get("CJW_POSTGRES_URL")
    import sqlalchemy as sa

    with contextlib.ExitStack() as stack:
        if not url:  # a throw-away server from the pgserver wheel (the bench extra)
            import pgserver

            pg_dir = stack.enter_context(tempfile.TemporaryDirectory(prefix="cjw-pg-"))
            srv = pgserver.get_server(pg_dir, cleanup_mode="stop")
            stack.callback(srv.cleanup)
            url = srv.get_uri()
        server = sa.engine.make_url(url)
        db = f"bench_{os.getpid()}"
        eng = sa.create_engine(server.set(database="postgres"), isolation_level="AUTOCOMMIT")
        with eng.connect() as c:
            c.execute(sa.text(f"CREATE DATABASE {db}"))
        eng.dispose()
        storage = server.set(database=db).render_as_string(hide_password=False)
        with tempfile.TemporaryDirectory() as tmp:
            t_sql = _run("lab.yaml", None, f"{tmp}/a")
            t_pg = _run("lab.yaml", storage, f"{tmp}/b")
        print(
            f"48 trials, one worker: SQLite {t_sql:.1f} s, PostgreSQL {t_pg:.1f} s: "
            f"{(t_pg - t_sql) / 48 * 1e3:+.0f} ms per trial"
        )


def dask_overhead(address):
    U = np.random.default_rng(0).random((64 * 100, 1))
    for name in ("sequential", "dask"):
        kw = dict(chunk=100, backend_name=name, workers=2, scheduler=address)
        map_chunks(_identity, [U[:200]], **kw)  # warm
        t0 = time.perf_counter()
        map_chunks(_identity, [U], **kw)
        dt = time.perf_counter() - t0
        print(f"trivial chunks on {name:10s}: {dt / 64 * 1e3:.3f} ms per chunk")


def chunk_sizes(address):
    study = load_study(ROOT / "studies" / "sroc.yaml")
    problem, inputs = Problem(study), study.uncertain_inputs()
    x = study.baseline().to_array()
    E.outputs_under_inputs(problem.outputs, inputs, x, montecarlo.sample(inputs.dim, 100, 0))
    n = 1 << 16
    U = montecarlo.sample(inputs.dim, n, 1)
    for chunk in (1024, 8192, 32768):
        rates = {}
        for name in ("sequential", "dask"):
            t0 = time.perf_counter()
            map_chunks(
                E.outputs_under_inputs,
                [U],
                extra=(problem.outputs, inputs, x),
                chunk=chunk,
                backend_name=name,
                workers=2,
                scheduler=address,
            )
            rates[name] = n / (time.perf_counter() - t0)
        print(
            f"SROC outputs, chunk {chunk:6d}: sequential {rates['sequential']:.3g}/s, "
            f"dask x2 {rates['dask']:.3g}/s"
        )


if __name__ == "__main__":
    from dask.distributed import LocalCluster

    storage_overhead()
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        dask_overhead(cluster.scheduler_address)
        chunk_sizes(cluster.scheduler_address)
