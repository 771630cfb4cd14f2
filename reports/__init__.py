"""Static HTML reports of a run, readable offline.

``write_reports(out_dir)`` renders ``index.html``, ``optimisation.html``,
``sensitivity.html``, ``robustness.html`` and ``transient.html`` from the
run's JSON files with Jinja2 templates; plotly's JavaScript is written once
beside them (``plotly.min.js``), so the pages never fetch anything.
Regenerate with ``python -m reports RESULTS_DIR``.
"""

from .render import write_reports

__all__ = ["write_reports"]
