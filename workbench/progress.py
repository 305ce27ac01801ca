"""Progress bars of long jobs (campaigns, long runs, fits) through ``tqdm.auto``.

``tqdm.auto`` draws a widget in Jupyter (when ``ipywidgets`` is installed; text
otherwise) and text on a terminal. ``progress`` arguments everywhere mean:
``True`` always show (also with output redirected), ``False`` never, ``None``
(default) show on a terminal (stderr a TTY) or in a Jupyter kernel.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["interactive", "enabled", "make_bar", "TickProgress", "LONG_RUN_TICKS"]

#: runs with at least this many base ticks get a bar when ``progress`` is None
LONG_RUN_TICKS = 50_000


def interactive() -> bool:
    """Whether the session is a terminal (stderr a TTY) or a Jupyter kernel."""
    if "ipykernel" in sys.modules:
        try:
            from IPython import get_ipython

            shell = get_ipython()
            if shell is not None and getattr(shell, "kernel", None) is not None:
                return True
        except ImportError:  # pragma: no cover - ipykernel without IPython
            pass
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):  # a closed or replaced stderr
        return False


def enabled(progress: bool | None) -> bool:
    """Resolve a ``progress`` argument (True, False or None = :func:`interactive`)."""
    if progress is None:
        return interactive()
    if not isinstance(progress, bool):
        from plants.errors import InputError

        raise InputError(f"progress = {progress!r}: expected True, False or None")
    return progress


def make_bar(total: int, desc: str, unit: str, progress: bool | None = None) -> Any:
    """A ``tqdm.auto`` bar on stderr, or None when progress is off or nothing is to do.

    Parameters
    ----------
    total : int
        Number of steps.
    desc : str
        Label.
    unit : str
        Unit of a step (``run``, ``s`` ...).
    progress : bool or None
        See the module docstring.
    """
    if total <= 0 or not enabled(progress):
        return None
    kwargs = {"total": total, "desc": desc, "unit": unit, "file": sys.stderr,
              "dynamic_ncols": True, "smoothing": 0.1}
    import importlib.util

    if importlib.util.find_spec("ipywidgets") is not None:
        try:
            from tqdm.auto import tqdm

            return tqdm(**kwargs)
        except ImportError:  # an ipywidgets tqdm cannot use: the text bar
            pass
    from tqdm.std import tqdm as text_tqdm  # what tqdm.auto gives without ipywidgets

    return text_tqdm(**kwargs)


class TickProgress:
    """A bar over a run's simulated time, updated every ``every`` ticks.

    The engine compares the tick index with the next report tick (one integer
    comparison per tick) and calls :meth:`tick` only then.

    Parameters
    ----------
    bar : tqdm
        The bar (total in simulated seconds).
    n : int
        Ticks of the run.
    tick : float
        Base tick, s.
    """

    def __init__(self, bar: Any, n: int, tick: float) -> None:
        self.bar = bar
        self.tick_s = float(tick)
        self.every = max(1, n // 200)
        self.done = 0

    @classmethod
    def maybe(cls, progress: bool | None, n: int, tick: float, name: str) -> TickProgress | None:
        """A bar for a run of ``n`` ticks, or None (off; or short, when ``progress`` is None)."""
        if progress is None and n < LONG_RUN_TICKS:
            return None
        bar = make_bar(round(n * tick), f"run {name}", "s", progress)
        return None if bar is None else cls(bar, n, tick)

    def tick(self, k: int) -> int:
        """Report tick ``k`` reached; returns the next tick to report at."""
        s = round(k * self.tick_s)
        if s > self.done:
            self.bar.update(s - self.done)
            self.done = s
        return k + self.every

    def close(self, n_valid: int) -> None:
        """Final update and close."""
        self.tick(max(0, n_valid - 1))
        self.bar.close()
