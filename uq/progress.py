"""Progress of long steps: plain lines, or a bar when the receiver draws one.

Every long step (search batches, Sobol and Monte-Carlo chunks, calibration
fits) reports through a ``progress`` callable that takes one line of text
(``print`` works). A receiver that also has an ``advance(task, done, total,
line)`` method (the command line's terminal reporter) is told every step
instead and draws a progress bar with an ETA; a plain callable gets only the
lines the step chooses to print, so the output to a file or a pipe stays as
it was.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["step"]


def step(
    progress: Callable[[str], None] | None,
    line: str,
    *,
    task: str,
    done: int,
    total: int,
    emit: bool = True,
) -> None:
    """Report ``done`` of ``total`` units of ``task``.

    Parameters
    ----------
    progress : callable or None
        The receiver; None reports nothing.
    line : str
        The plain line of this step (printed by plain receivers when ``emit``).
    task : str
        Name of the bar (one bar per task; a new ``total`` starts a new bar).
    done, total : int
        Units done so far and in all.
    emit : bool
        Whether a plain receiver prints ``line`` at this step.
    """
    if progress is None:
        return
    advance = getattr(progress, "advance", None)
    if advance is not None:
        advance(task, done, total, line)
    elif emit:
        progress(line)
