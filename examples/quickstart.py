"""The main job: the quick preset settled, run with a progress bar into an HDF5 file, q(t) and its
saturation fit, a q(t) plot and a cross-section snapshot. About half a minute on 2 idle cores
(33 s measured; the preset's engine sorts its rows every 1000 steps, ``engine.sort_every``).

    PYTHONPATH=python python examples/quickstart.py [OUTPUT_DIR]

The quick preset (tumbler.presets.quick) keeps the paper's drum diameter, rotation, beads and
contact law except: an 8 mm periodic drum length, k_n = 200 N/m and 8 s of rotation (its
``notes`` say why). TUMBLER_QUICKSTART_DURATION=<seconds> shortens the run (used by tests).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg

import tumbler
from tumbler.analysis import fit_saturation
from tumbler.analysis.plots import plot_order_parameter
from tumbler.io import Trajectory, save_snapshot


def main(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = tumbler.presets.quick(fill=0.5, r_small=1.0e-3, small_fraction=0.5)
    cfg.run.duration = float(os.environ.get("TUMBLER_QUICKSTART_DURATION", cfg.run.duration))
    print(cfg.description)
    for note in cfg.notes:
        print("  -", note)
    experiment = tumbler.from_config(cfg, threads=2)  # the Simulation, filled, and its config
    sim = experiment.simulation
    print(f"{sim.n_particles} beads, dt = {sim.dt:.3g} s")
    print(experiment.settle(progress=True))
    h5 = out_dir / "quickstart.h5"
    result = experiment.run(output=h5)  # the config's duration and sample interval

    with Trajectory(h5) as tr:
        t, q = tr.observable("q")
        _, angle = tr.observable("angle_of_repose")
    # warn=False: the verdict (fit.reliable, fit.problems) is printed below and drawn on the plot
    fit = fit_saturation(t, q, warn=False) if len(t) >= 4 else None
    fig = plot_order_parameter(t, q, fit, label="quick preset")
    FigureCanvasAgg(fig)
    fig.savefig(out_dir / "quickstart_q.png", dpi=150, bbox_inches="tight")
    snap, t_snap = save_snapshot(h5, out_dir / "quickstart_snapshot.png")

    print(f"run: {result.steps} steps in {result.wall_time:.1f} s "
          f"({result.particle_steps_per_second:.3g} particle-steps/s)")  # fmt: skip
    print(f"q: {q[0]:.3f} at t = 0 -> {q[-1]:.3f} at t = {t[-1]:.2f} s")
    if fit is not None:
        print(f"fit q_inf (1 - exp(-t/t_c)): {fit} (paper, 40 s run: 0.644 +- 0.040, "
              "6.1 +- 0.3 s)")  # fmt: skip
        if not fit.reliable:
            print("  the run is too short or too noisy for q_inf and t_c to mean much: run "
                  "longer (cfg.run.duration) before quoting them")  # fmt: skip
    half = len(angle) // 2
    print(f"dynamic angle of repose (second half): {abs(angle[half:]).mean():.1f} deg")
    print(f"wrote {h5}, {h5.with_suffix('.xdmf')}, {out_dir / 'quickstart_q.png'}, {snap}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("quickstart_output"))
