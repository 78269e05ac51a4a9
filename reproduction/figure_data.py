"""What the reproduction's notebooks read: a figure's planned sweep and whatever of its tables
exist (none, some or all of its cases may have finished).

The notebooks in ``notebooks/fig_*.ipynb`` import this module from ``<repo>/reproduction``. The
repository root is ``$TUMBLER_REPO`` (default: the parent of the working directory, i.e. the
repository when a notebook runs in ``notebooks/``), the tables ``$TUMBLER_RESULTS/<figure>/``
(default ``<repo>/reproduction/results``), laid out as ``run_figure.py`` writes them.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tumbler import sweeps
from tumbler.io import Trajectory
from tumbler.run_summary import RunSummary

__all__ = [
    "FIG5_AT_6000_R",
    "FigureResults",
    "error_bar",
    "fig5_at_6000",
    "fig7_at_6000",
    "finished_cases",
    "finished_runs",
    "load_figure",
    "no_finished_run",
    "over_seeds",
    "paths",
    "rows_at",
    "run_file_parser",
    "split_at_paper_scale",
    "uniform_times",
]

#: Where ``run_figure.py`` keeps a figure's run files by default (scratch, never committed).
WORKDIR = Path("/work/runs/reproduction")


def paths() -> tuple[Path, Path, Path]:
    """(repository root, results root, the paper's figure data) from the environment."""
    root = Path(os.environ.get("TUMBLER_REPO", "..")).resolve()
    results = Path(os.environ.get("TUMBLER_RESULTS", root / "reproduction" / "results"))
    return root, results.resolve(), root / "reproduction" / "paper_data"


def finished_runs(figure: str, workdir: Path | None = None) -> list[tuple[str, Path]]:
    """(case name, run file) of every case of ``figure`` (its sweep file in
    ``reproduction/figures/``) whose run file in ``workdir`` (default ``WORKDIR / figure``) is
    complete, in the sweep's order: what the scripts that read run files (wall_slip.py,
    q_weighting.py) go over."""
    work = workdir or WORKDIR / figure
    spec = sweeps.load_sweep(Path(__file__).resolve().parent / "figures" / f"{figure}.toml")
    found = []
    for case in spec.cases:
        path = work / f"{case.name}.h5"
        if not path.is_file():
            continue
        with Trajectory(path) as tr:  # the status only: no frame is read
            if tr.status == "complete":
                found.append((case.name, path))
    return found


def run_file_parser(description: str, default_figure: str) -> argparse.ArgumentParser:
    """The command line of a script over a figure's run files: FIGURE and ``--workdir``."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("figure", nargs="?", default=default_figure)
    p.add_argument(
        "--workdir",
        type=Path,
        default=None,
        help=f"the figure's work directory (default {WORKDIR}/FIGURE)",
    )
    return p


def no_finished_run(figure: str, workdir: Path | None) -> int:
    """Say that ``figure`` has no finished run file; the exit status for it (1)."""
    print(f"no finished run of {figure} in {workdir or WORKDIR / figure}")
    return 1


def _config_value(config, key: str):
    if "." not in key:
        return getattr(config, key)
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


@dataclass
class FigureResults:
    """One figure: its planned sweep (``reproduction/figures/<name>.toml``), its results table
    (every row of results.csv; empty when nothing has run) and the directory of its tables."""

    name: str
    sweep: sweeps.Sweep
    table: pd.DataFrame
    directory: Path

    @property
    def finished(self) -> pd.DataFrame:
        """The rows of the finished cases (status complete), in the table's order; read a
        parameter the table has no column for with :meth:`value`."""
        if self.table.empty or "status" not in self.table:
            return self.table.iloc[0:0]
        return self.table[self.table["status"] == "complete"].reset_index(drop=True)

    def status_line(self) -> str:
        """'<figure>: k of n cases finished' (n: the planned cases), the line the notebooks print
        and their test reads."""
        planned = {c.name for c in self.sweep.cases}
        done = set(self.finished["case"]) if "case" in self.finished else set()
        extra = len(done - planned)
        text = f"{self.name}: {len(done & planned)} of {len(planned)} cases finished"
        if extra:
            text += f" (and {extra} finished cases the sweep file no longer plans)"
        return text + f" [{self.directory}]"

    def value(self, rows: pd.DataFrame, key: str) -> np.ndarray:
        """``key`` (a config key such as ``mixture.r_small`` or ``seed``) of each row: the table's
        column where it has one, else the planned case's config, else the sweep's base value."""
        if key in rows and rows[key].notna().all():
            return rows[key].to_numpy()
        by_name = {c.name: c.config for c in self.sweep.cases}
        fallback = _config_value(self.sweep.cases[0].config, key)
        return np.array(
            [_config_value(by_name[c], key) if c in by_name else fallback for c in rows["case"]]
        )

    def table_of(self, case: str, kind: str) -> pd.DataFrame | None:
        """``<case>.<kind>.csv`` (kind: series, shells, centroids, snapshots), None if absent."""
        path = self.directory / f"{case}.{kind}.csv"
        return pd.read_csv(path) if path.exists() else None

    def scale(self) -> str:
        """The scale the sweep runs at, read from its resolved case configs: drum length and
        diameter, rotation rate, run duration, stiffness; and the bead counts of finished cases."""

        def values(key: str, unit: str, factor: float = 1.0) -> str:
            found = sorted({float(_config_value(c.config, key)) for c in self.sweep.cases})
            return ", ".join(f"{factor * v:g}" for v in found) + (f" {unit}" if unit else "")

        text = (
            f"{len(self.sweep)} cases; drum D = {values('drum.diameter', 'mm', 1e3)}, "
            f"periodic length L = {values('drum.length', 'mm', 1e3)} (paper: 25 mm); "
            f"{values('drum.rpm', 'rpm')}; {values('run.duration', 's')} of rotation per case; "
            f"k_n = {values('contact.k_n', 'N/m')}, "
            f"gamma_s/gamma_n = {values('contact.gamma_s_ratio', '')}"
        )

        def span(x, unit: str) -> str:
            lo, hi = f"{x.min():.3g}", f"{x.max():.3g}"
            return f"{lo} {unit}" if lo == hi else f"{lo}-{hi} {unit}"

        done = self.finished
        if len(done):
            text += f"; finished cases: {span(done['n_particles'].astype(float), 'beads')}"
            text += f", {span(done['duration'].astype(float), 's')} recorded"
        return text


def load_figure(name: str, root: Path | None = None, results: Path | None = None) -> FigureResults:
    """The planned sweep ``reproduction/figures/<name>.toml`` and the tables found in
    ``<results>/<name>/`` (:func:`paths` gives the defaults)."""
    default_root, default_results, _ = paths()
    root = default_root if root is None else Path(root)
    results = default_results if results is None else Path(results)
    spec = sweeps.load_sweep(root / "reproduction" / "figures" / f"{name}.toml")
    directory = results / name
    path = directory / "results.csv"
    table = pd.read_csv(path) if path.exists() else pd.DataFrame(columns=["case", *spec.varied])
    # Every observable column exists (NaN where the sweep did not ask for it, or nothing ran),
    # so that a notebook reads them the same way whatever has finished.
    for column, default in {"status": "", **RunSummary().as_row()}.items():
        if column not in table:
            table[column] = pd.Series(dtype=object if isinstance(default, str) else float)
    return FigureResults(name=name, sweep=spec, table=table, directory=directory)


def finished_cases(
    names: tuple[str, ...], keys: dict[str, str], root: Path | None = None,
    results: Path | None = None,
) -> pd.DataFrame:  # fmt: skip
    """The finished cases of the figures ``names`` as one table (a figure and the sweeps that
    run the same cases with other seeds or at another scale: a point's rows are then its
    seeds), with the config values ``keys`` (column name -> config key) as columns and the
    k_n [N/m] and drum length [m] of each in ``k_n_`` and ``length_``."""
    keys = {**keys, "k_n_": "contact.k_n", "length_": "drum.length"}
    frames = []
    for name in names:
        fig = load_figure(name, root, results)
        rows = fig.finished.copy()
        for column, key in keys.items():
            rows[column] = pd.to_numeric(pd.Series(fig.value(rows, key), index=rows.index))
        frames.append(rows)
    found = [f for f in frames if len(f)]
    return pd.concat(found, ignore_index=True) if found else frames[0]


def rows_at(rows: pd.DataFrame, **where: float) -> pd.DataFrame:
    """The rows whose columns equal ``where`` (floats compared to rounding)."""
    keep = np.ones(len(rows), dtype=bool)
    for column, value in where.items():
        keep &= np.isclose(rows[column].to_numpy(dtype=float), value, rtol=1e-6, atol=1e-12)
    return rows[keep]


#: Fig. 5's series that has run at 6000 N/m (``filling_6000``): r [m]
FIG5_AT_6000_R = 0.75e-3


def fig5_at_6000(root: Path | None = None, results: Path | None = None) -> pd.DataFrame:
    """Fig. 5's 0.75 mm series at 6000 N/m in the 8 mm drum with the default (own-spin) law,
    35 s: ``filling_6000`` and ``scale``'s Phi = 0.5 case (the same mixture at 50 % fill); one
    table with the columns ``r`` [m] and ``fill`` (nominal)."""
    keys = {"r": "mixture.r_small", "fill": "fill.filling_fraction",
            "duration_": "run.duration"}  # fmt: skip
    rows = finished_cases(("filling_6000", "scale"), keys, root, results)
    return rows_at(rows, k_n_=6000.0, length_=0.008, r=FIG5_AT_6000_R, duration_=35.0)


def fig7_at_6000(root: Path | None = None, results: Path | None = None) -> pd.DataFrame:
    """Fig. 7's finished cases at 6000 N/m in the 8 mm drum with the default (own-spin) law,
    50 % fill: Phi = 0.75-0.917 from ``size_ratio_6000``, the ends (Phi = 0.5 and 0.958) from
    ``scale``, Phi = 0.667 (the headline case) from ``time_series_own_spin``; one table with
    the column ``phi`` = r / R."""
    keys = {"r": "mixture.r_small", "r_large": "mixture.r_large",
            "fill": "fill.filling_fraction"}  # fmt: skip
    rows = finished_cases(("size_ratio_6000", "scale", "time_series_own_spin"), keys, root,
                          results)  # fmt: skip
    rows = rows_at(rows, k_n_=6000.0, length_=0.008, fill=0.5)
    return rows.assign(phi=rows["r"] / rows["r_large"])


#: The stiffnesses [N/m] the split drum has run at in the paper's own drum, the paper's last
SPLIT_PAPER_DRUM_K_N = (6000.0, 6.0e4)


def split_at_paper_scale(root: Path | None = None, results: Path | None = None) -> pd.DataFrame:
    """The split drum of Figs. 8-10 at the paper's own scale with the default (own-spin) law:
    ``scale_split``'s cases with the paper's 4420 beads in its 25 mm drum, both directions;
    one table with the column ``rpm`` (> 0: counter-clockwise, the paper's sense). In each
    direction only the cases at the stiffest k_n that has finished there: the paper's own
    6e4 N/m once it has, 6000 N/m until then (the centroid's t_c follows the stiffness up to
    6e4 N/m, docs/reproduction.md, "Scale")."""
    keys = {"rpm": "drum.rpm", "n_small": "fill.n_small", "n_large": "fill.n_large"}
    rows = finished_cases(("scale_split",), keys, root, results)
    drum = rows_at(rows, length_=0.025, n_small=3410, n_large=1010)
    k_n = drum["k_n_"].to_numpy(dtype=float)
    drum = drum[np.isclose(k_n[:, None], SPLIT_PAPER_DRUM_K_N, rtol=1e-6).any(axis=1)]
    stiffest = drum.groupby(np.sign(drum["rpm"]))["k_n_"].transform("max")
    return drum[np.isclose(drum["k_n_"], stiffest, rtol=1e-6)]


def over_seeds(rows: pd.DataFrame, by: list[str], columns: list[str]) -> pd.DataFrame:
    """Mean and seed-to-seed standard deviation (ddof = 1; NaN for a single seed) of
    ``columns`` over the rows that share the values of ``by``; ``n`` counts the seeds with a
    finite value of the first column."""
    out = []
    for key, group in rows.groupby(by, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(by, key, strict=True))
        for col in columns:
            x = pd.to_numeric(group[col], errors="coerce").to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            row[col] = float(x.mean()) if x.size else math.nan
            row[f"{col}_spread"] = float(x.std(ddof=1)) if x.size > 1 else math.nan
            if col == columns[0]:
                row["n"] = int(x.size)
        out.append(row)
    return pd.DataFrame(
        out, columns=[*by, *(c for col in columns for c in (col, f"{col}_spread")), "n"]
    )


def error_bar(points: pd.DataFrame, column: str) -> np.ndarray:
    """The error bar of ``column`` at each point of :func:`over_seeds`: the seed-to-seed spread
    where two or more seeds have a value, else the mean of the fits' own standard errors
    (``<column>_err``, which ``over_seeds`` must have averaged too), which understate it."""
    spread = points[f"{column}_spread"].to_numpy(dtype=float)
    fit = points[f"{column}_err"].to_numpy(dtype=float)
    return np.where(np.isfinite(spread), spread, fit)


def uniform_times(t) -> np.ndarray:
    """The uniform sample times a committed series was recorded at, t_0 + k dt: the tables
    print six significant digits, which leaves the spacing uneven by up to 1e-3 of a sample
    interval, more than ``fluctuation_spectrum`` accepts. Raises ValueError if the times are
    not uniform to within that rounding."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return t
    k = np.arange(t.size)
    step, start = np.polyfit(k, t, 1)  # least squares: every sample's rounding averages out
    grid = start + step * k
    if np.max(np.abs(t - grid)) > 1e-2 * step:
        raise ValueError("the sample times are not uniformly spaced")
    return grid
