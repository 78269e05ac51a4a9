"""Progress bars: tqdm in a terminal, tqdm's notebook widget in Jupyter (if ipywidgets is
installed; else no bar, rather than a text bar that a notebook prints line after line)."""

from __future__ import annotations

import sys

from tqdm.std import tqdm as terminal_tqdm


def in_notebook() -> bool:
    """True inside a Jupyter kernel (IPython's ZMQ shell)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except AttributeError:
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def tqdm_class():
    """The tqdm class to use here, or None for no bar."""
    if in_notebook():
        try:  # only in Jupyter, and optional there: ipywidgets may be missing
            import ipywidgets  # noqa: F401  (tqdm.notebook needs it)
            from tqdm.notebook import tqdm
        except ImportError:
            return None
        return tqdm
    return terminal_tqdm


def progress_bar(total: float, initial: float = 0.0, disable: bool = False, **options):
    """A tqdm bar over ``total`` (disabled where no bar fits, see :func:`tqdm_class`)."""
    cls = tqdm_class()
    if cls is None:
        cls, disable = terminal_tqdm, True
    return cls(total=total, initial=min(initial, total), disable=disable, **options)


def set_progress(bar, value: float) -> None:
    """Move ``bar`` to ``value``, clamped to [0, total] (round-off in the simulated time can
    put the last sample a hair past the end, which tqdm warns about and shows as ETA -00:00)."""
    total = bar.total if bar.total is not None else value
    bar.update(min(max(value, 0.0), total) - bar.n)  # redraws at most every mininterval
