"""tumbler: discrete element simulations of rotating drums filled with granular mixtures.

SI units throughout (m, s, kg, rad); presets and the command line may speak mm and rpm.
"""

from tumbler import presets
from tumbler._core import SimulationError
from tumbler.contact import ContactParams
from tumbler.drum import Drum
from tumbler.simulation import Simulation

__version__ = "0.1.0"


def sweep(sweep_file, out_dir, **options):
    """Run a sweep (many cases, one table) on dask.distributed; returns a pandas DataFrame.
    See :func:`tumbler.sweeps.sweep` (imported on first use: dask and pandas load slowly)."""
    from tumbler.sweeps import sweep as run_sweep

    return run_sweep(sweep_file, out_dir, **options)


__all__ = [
    "ContactParams",
    "Drum",
    "Simulation",
    "SimulationError",
    "__version__",
    "presets",
    "sweep",
]
