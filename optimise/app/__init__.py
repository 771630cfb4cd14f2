"""The application layer: the command line and the jobs it runs.

The only package that knows every other layer (``pyproject.toml``'s import-linter
contract; ``docs/architecture.md`` draws the picture):

* :mod:`optimise.app.cli` -- ``python -m optimise`` / ``cjw``: parses the command
  line and dispatches to the jobs;
* :mod:`optimise.app.run` -- the ``run`` job, end to end;
* :mod:`optimise.app.stages` -- the check's sentence and the run's stage table;
* :mod:`optimise.app.uq_steps` -- the UQ steps of a study (Sobol, Monte Carlo,
  capture, the surrogate);
* :mod:`optimise.app.calibrate_job` -- the ``calibrate`` job;
* :mod:`optimise.app.terminal` -- what the command line prints (tables, log, progress).
"""
