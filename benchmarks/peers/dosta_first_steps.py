"""How close LIGGGHTS's contact models come to tumbler's over the first steps of the community
drum benchmark (Dosta et al. 2024, case 2), where the two codes' trajectories have not yet
parted by chaos: both step the published bed of the soft variant (dt 1.6e-5 s) for ``--steps``
steps, LIGGGHTS once per ``--model`` of benchmarks/peers/dosta_liggghts.py, and the script prints,
per centre of mass coordinate, how far each LIGGGHTS model's lies from tumbler's [m].

The model tumbler runs (Hertz-Mindlin, the peers' damping, no tangential dashpot, the normal
force clamped at zero) is LIGGGHTS's ``matched``; LIGGGHTS's own defaults add a tangential
dashpot and let the normal dashpot pull. The closer model is the one the two codes share.

    python benchmarks/peers/dosta_first_steps.py --steps 1000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dosta_cost import CONFIGS, _peer_script, short_run_argv  # noqa: E402

COMPARE = _peer_script("dosta_compare")
DRIVER = _peer_script("dosta_liggghts")
CENTRES = [k for k in DRIVER.COLUMNS if k.startswith("com")]
#: Where the centres are in a row of the benchmark's observables (DRIVER.COLUMNS).
CENTRE_INDEX = [DRIVER.COLUMNS.index(k) for k in CENTRES]


def tumbler_centres(steps: int) -> np.ndarray:
    """tumbler's centres of mass (benchmark frame, [m]) after ``steps`` steps of the soft
    variant from the published bed, one thread."""
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config

    sim = from_config(Config.from_toml(CONFIGS["soft"]), threads=1).simulation
    sim.step(steps)
    row = COMPARE.observables(
        np.array([sim.time]), np.asarray(sim.positions)[None], np.asarray(sim.radii)
    )[0]
    return row[CENTRE_INDEX]


def liggghts_centres(steps: int, model: str, work: Path) -> np.ndarray:
    """LIGGGHTS's centres of mass after ``steps`` steps of the soft variant with ``model``."""
    out = work / f"{model}.csv"
    argv = short_run_argv(DRIVER, "soft", steps, out, work / model, "--model", model)
    DRIVER.run(DRIVER.parse_args(argv))
    return COMPARE.read_csv(out)[-1][CENTRE_INDEX]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    ours = tumbler_centres(args.steps)
    with tempfile.TemporaryDirectory() as tmp:
        theirs = {m: liggghts_centres(args.steps, m, Path(tmp)) for m in sorted(DRIVER.MODELS)}
    t = args.steps * DRIVER.VARIANTS["soft"].dt
    print(f"\n|LIGGGHTS - tumbler| [m] after {args.steps} steps ({t:g} s) of the soft variant:")
    print(f"{'centre':10s} " + " ".join(f"{m:>12s}" for m in theirs))
    for k, name in enumerate(CENTRES):
        print(f"{name:10s} " + " ".join(f"{abs(v[k] - ours[k]):12.3e}" for v in theirs.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
