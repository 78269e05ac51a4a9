"""What the reproduction's figure set costs: measured where a case has run, projected where not.

    python reproduction/cost.py [FIGURE ...] [--markdown]

For every figure sweep (``reproduction/figures/``) it prints the cases, how many have finished
(``reproduction/results/FIGURE/results.csv``), the CPU hours they took here and a projection of
the whole figure, here and at paper scale:

- a case run by the sweep counts its measured CPU time (``cpu_time_s``: fill, settling,
  rotation and analysis on one thread), or its wall time where the table has no CPU time
  (cases recorded before sweeps measured it; wall time is CPU time only while no more runs
  than cores share the machine);
- every other case (unfinished, resumed, whose wall time covers its last part only, or adopted
  from the calibration, which the sweep did not time) counts its rotation steps
  (particles x duration / dt of its config, as ``tumbler sweep --plan`` counts them) at the
  median rate of the figure's
  finished cases (particle-steps per CPU second of rotation: each run's measured rate per wall
  second times its wall / CPU time; without any,
  the median of the finished cases at the same k_n in all figures, else of all of them).
  Settling adds 1-3 % to a 35 s case, about 4 % to a 10 s one;
- paper scale is the 25 mm drum at k_n = 6e4 N/m: 25 / 8 times the beads and
  sqrt(6e4 / k_n) times the steps (dt scales as 1 / sqrt(k_n) at fixed restitution).

The rate measured on this 2-core machine with two runs side by side is what a sweep with two
workers gets; it differs from session to session (the machines do), so the projection of
unfinished cases is good to a few tens of per cent.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from tumbler import sweeps

HERE = Path(__file__).resolve().parent
#: The timing columns of a results table (tumbler.sweeps.run_case's record).
TIMING = ["wall_time_s", "cpu_time_s", "particle_steps_per_second"]
FIGURES = HERE / "figures"
RESULTS = HERE / "results"

PAPER_LENGTH = 0.025  #: the paper's periodic drum length [m]
PAPER_K_N = 6.0e4  #: the paper's normal stiffness as it states it [N/m]


def figure_cases(name: str) -> pd.DataFrame:
    """One row per case of figure ``name``: its config's k_n, length, particles, rotation steps
    and, where the sweep ran it, status, wall time and rate (from results.csv). The particles
    and dt are the config's (``Config.bead_counts``, ``Config.estimate``: what the run fills
    and steps with, without filling the bed)."""
    spec = sweeps.load_sweep(FIGURES / f"{name}.toml")
    done = RESULTS / name / "results.csv"
    measured = pd.read_csv(done) if done.is_file() else None
    rows = []
    for case in spec.cases:
        cfg = case.config
        n_particles = sum(cfg.bead_counts())
        steps = n_particles * cfg.run.duration / cfg.estimate().dt
        rows.append({"figure": name, "case": case.name, "k_n": cfg.contact.k_n,
                     "length": cfg.drum.length, "n_particles": n_particles,
                     "rotation_particle_steps": steps})  # fmt: skip
    table = pd.DataFrame(rows)
    if measured is not None:
        if "cpu_time_s" not in measured:  # tables from before sweeps measured CPU time
            measured["cpu_time_s"] = math.nan
        measured = measured[["case", "status", "started_as", *TIMING]]
        table = table.merge(measured, on="case", how="left")
    else:
        table[["status", "started_as"]] = ""
        table[TIMING] = math.nan
    return table


def cost(tables: list[pd.DataFrame]) -> pd.DataFrame:
    """The per-figure summary of figure_cases tables: cases, finished, CPU hours measured,
    projected total here and at paper scale."""
    cases = pd.concat(tables, ignore_index=True)
    if "cpu_time_s" not in cases:
        cases["cpu_time_s"] = math.nan
    # CPU seconds where measured, else wall seconds; the rate per CPU second likewise
    cases["cpu_s"] = cases["cpu_time_s"].fillna(cases["wall_time_s"])
    cases["rate"] = cases["particle_steps_per_second"] * (cases["wall_time_s"] / cases["cpu_s"])
    cases["rate"] = cases["rate"].fillna(cases["particle_steps_per_second"])
    cases["finished"] = cases["status"].eq("complete")
    cases["measured"] = cases["finished"] & cases["started_as"].eq("new")  # timed whole
    rated = cases[cases["finished"] & cases["rate"].notna()]
    everywhere = rated["rate"].median()
    by_k = rated.groupby("k_n")["rate"].median()
    rows = []
    for name, fig in cases.groupby("figure", sort=False):
        own = fig.loc[fig["finished"], "rate"].dropna()
        k_n = float(fig["k_n"].iloc[0])
        rate = own.median() if len(own) else by_k.get(k_n, everywhere)
        cpu_s = np.where(fig["measured"], fig["cpu_s"], fig["rotation_particle_steps"] / rate)
        scale = (PAPER_LENGTH / fig["length"]) * np.sqrt(PAPER_K_N / fig["k_n"])
        lengths = ", ".join(f"{1e3 * x:g}" for x in sorted(fig["length"].unique()))
        stiffnesses = ", ".join(f"{k:.3g}" for k in sorted(fig["k_n"].unique()))
        rows.append({"figure": name, "cases": len(fig), "finished": int(fig["finished"].sum()),
                     "k_n [N/m]": stiffnesses, "L [mm]": lengths,
                     "rate [particle-steps/s]": rate,
                     "CPU h measured": fig.loc[fig["measured"], "cpu_s"].sum() / 3600,
                     "CPU h here (projected)": cpu_s.sum() / 3600,
                     "CPU h still to run": cpu_s[~fig["finished"].to_numpy()].sum() / 3600,
                     "CPU h at paper scale": (cpu_s * scale).sum() / 3600})  # fmt: skip
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The table as a Markdown pipe table, numbers to three significant digits."""

    def cell(x) -> str:
        return f"{x:.3g}" if isinstance(x, float) else str(x)

    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += [
        "| " + " | ".join(cell(x) for x in row) + " |" for row in table.itertuples(index=False)
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("figures", nargs="*", help="figure names (default: all)")
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = p.parse_args(argv)
    names = args.figures or [f.stem for f in sorted(FIGURES.glob("*.toml"))]
    unknown = [n for n in names if not (FIGURES / f"{n}.toml").is_file()]
    if unknown:
        print(f"no such figure: {', '.join(unknown)} (see {FIGURES})", file=sys.stderr)
        return 2
    table = cost([figure_cases(n) for n in names])
    if args.markdown:
        print(markdown(table))
    else:
        print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    total = table[
        ["CPU h measured", "CPU h here (projected)", "CPU h still to run", "CPU h at paper scale"]
    ].sum()
    print("total: " + ", ".join(f"{k} {v:.1f}" for k, v in total.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
