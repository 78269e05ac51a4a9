"""Files: HDF5 trajectories (H5MD layout; ``HDF5Output`` is the output of a recorded run),
checkpoints and restarts, XDMF sidecars, snapshots,
export to LAMMPS dumps, VTU/VTP and H5MD in nm for MDAnalysis (``export_frames``,
:mod:`tumbler.io.export`), and other codes'
trajectories read into one in-memory ``Frames`` (``open_frames`` = ``tumbler.open``,
``read_lammps_dump``). Every HDF5 file written here carries its format version
(:mod:`tumbler.io.format`: ``FORMAT_VERSION``; older files are read as the current layout, newer
ones refused with :class:`FormatVersionError`)."""

from tumbler.io.dump import open_frames, read_drum_toml, read_lammps_dump
from tumbler.io.export import export as export_frames
from tumbler.io.format import FORMAT_VERSION, FormatVersionError
from tumbler.io.frames import Frames
from tumbler.io.hdf5 import (
    CorruptDataError,
    HDF5Output,
    OutputWriteError,
    ResumeWarning,
    Trajectory,
    TrajectoryWriter,
    git_commit,
    load_checkpoint,
    read_checkpoint,
    recorded_observer,
    recorded_observers,
)
from tumbler.io.snapshot import save_snapshot, snapshot_figure
from tumbler.io.xdmf import write_xdmf, xdmf_path

__all__ = [
    "FORMAT_VERSION",
    "FormatVersionError",
    "Frames",
    "HDF5Output",
    "OutputWriteError",
    "Trajectory",
    "TrajectoryWriter",
    "export_frames",
    "git_commit",
    "load_checkpoint",
    "open_frames",
    "read_checkpoint",
    "read_drum_toml",
    "read_lammps_dump",
    "recorded_observer",
    "recorded_observers",
    "CorruptDataError",
    "ResumeWarning",
    "save_snapshot",
    "snapshot_figure",
    "write_xdmf",
    "xdmf_path",
]
