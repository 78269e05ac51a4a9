"""How well does one run pin its angle of repose down? The standard error of each time average.

    python reproduction/angle_sampling.py [FIGURE ...] [--after SECONDS]

For every case of the figures given (default: repose, repose_length, repose_own_spin,
repose_own_spin_seed1) whose committed ``<case>.series.csv`` holds the angle, this prints,
over the frames after ``--after`` seconds (default: where the run summary's average starts,
STEADY_AFTER_REVOLUTIONS revolutions of base.toml's drum, 4 s at its 15 rpm):

- the mean |angle| [deg] (the results table's ``angle_of_repose``) and its scatter over time;
- tau [s], the integrated autocorrelation time of the series (the sum of its autocorrelation
  up to its first negative value, times the frame interval);
- the standard error of the mean, sd sqrt(2 tau / T) for T seconds of frames: what a second
  run of the same length, from another instant of the same flow, would differ by.

Reading committed tables only: it runs in seconds, beside any sweep.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
import tomllib
from scipy import signal

from tumbler.run_summary import STEADY_AFTER_REVOLUTIONS

HERE = Path(__file__).resolve().parent
FIGURES = ("repose", "repose_length", "repose_own_spin", "repose_own_spin_seed1")


def steady_start() -> float:
    """[s] where the run summary's time average starts in the figures' drum (base.toml)."""
    with open(HERE / "base.toml", "rb") as stream:
        rpm = tomllib.load(stream)["drum"]["rpm"]
    return STEADY_AFTER_REVOLUTIONS * 60.0 / abs(rpm)


def autocorrelation_time(x: np.ndarray, interval: float) -> float:
    """The integrated autocorrelation time [s] of the samples ``x`` taken ``interval`` s apart:
    interval (1/2 + sum of the autocorrelation at lags 1, 2, ... up to its first negative
    value). interval / 2 for uncorrelated samples."""
    y = np.asarray(x, dtype=float) - np.mean(x)
    if y.size < 3 or not np.any(y):
        raise ValueError("need at least 3 samples that are not all equal")
    rho = signal.correlate(y, y, mode="full", method="fft")[y.size - 1 :] / float(y @ y)
    negative = np.flatnonzero(rho < 0)
    last = negative[0] if negative.size else rho.size
    return interval * (0.5 + float(rho[1:last].sum()))


def standard_error(x: np.ndarray, interval: float) -> tuple[float, float]:
    """(standard error of the mean of ``x``, its autocorrelation time [s])."""
    tau = autocorrelation_time(x, interval)
    span = interval * len(x)
    return float(np.std(x)) * math.sqrt(2.0 * tau / span), tau


def case_rows(figure: str, after: float) -> list[dict]:
    """One row per committed angle series of ``figure``."""
    rows = []
    for path in sorted((HERE / "results" / figure).glob("*.series.csv")):
        series = pd.read_csv(path)
        if "angle_of_repose_deg" not in series:
            continue
        t = series["t_s"].to_numpy()
        angle = np.abs(series["angle_of_repose_deg"].to_numpy())[t >= after]
        angle = angle[np.isfinite(angle)]
        if angle.size < 3:
            continue
        se, tau = standard_error(angle, float(np.median(np.diff(t))))
        rows.append({"figure": figure, "case": path.name.removesuffix(".series.csv"),
                     "frames": angle.size, "mean": angle.mean(), "sd": angle.std(),
                     "tau_s": tau, "standard_error": se})  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("figures", nargs="*", default=list(FIGURES))
    p.add_argument("--after", type=float, default=steady_start(),
                   help="frames after this time [s] (default: %(default)g)")  # fmt: skip
    a = p.parse_args(argv)
    if not (math.isfinite(a.after) and a.after >= 0):
        p.error(f"--after must be a time >= 0 [s], got {a.after!r}")
    rows = [row for figure in a.figures for row in case_rows(figure, a.after)]
    if not rows:
        print(f"no committed angle series in {', '.join(a.figures)}")
        return 1
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_colwidth", 90):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
