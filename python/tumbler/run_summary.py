"""The paper's observables of one recorded run, read back from its HDF5 file.

:func:`summarize` turns a trajectory written by ``tumbler run`` (or a sweep case) into one flat
row of numbers: the saturation fit of q(t) with its standard errors, n_c, the main period of the
residual's Fourier spectrum, the dynamic angle of repose, the flowing layer (its depth, its
chord l and arc alpha, and its speeds and times, below), the settled packing, and for split
starts the centroid fits.

The flowing layer's speeds are four different quantities, each column named for what it is
(docs/analysis.md): ``mean_velocity_from_period`` is the paper's <v>, derived from the period
by T = alpha / Omega + l / <v> with T the residual's main period (the paper's 12.5 cm/s is
this); ``layer_pass_time`` is the measured time a bead spends in the layer per pass (the
l / <v> of that relation); ``surface_speed_mid_chord`` the downhill speed of the top beads at
mid-chord; ``mean_velocity`` (the column name kept for the committed tables) the chord average
of the layer, the mean over all its beads, lower than the others because most of them are near
the layer's ends and bottom. ``recirculation_period`` is alpha / Omega + l / ``mean_velocity``:
the period relation fed the chord average.
``q_random_start`` is the q a random mixture of the run's beads would give in its first frame
(the settled start; ``tumbler.analysis.random_mixture_q``): the floor that q of a mixed start
begins at and cannot be told from.

q is reported with its mean density rho_0 over the bed below the free surface (``reference =
"bed"``, ``tumbler.analysis.order_parameter``). A file whose q was recorded the other way
(``"filling_fraction"``: every file of format version 0 whose q recorded no reference, see
:mod:`tumbler.io.format`) has its q(t) recomputed from its frames when it holds a frame at
every sample; the ``*_by_f`` columns give
the fit of q with rho_0 = N_s / (f pi R^2 L), recorded or recomputed the same way, so that
both readings of the paper's formula can be compared on every run.
Everything is recomputed from the file, so a table built from these rows is never the only copy
of a result. Units: SI (s, m, m/s), angles in degrees.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tumbler.analysis import (
    centroid_distance,
    fit_damped_cosine,
    fit_saturation,
    fit_stretched_cosine,
    flowing_layer,
    fluctuation_spectrum,
    layer_pass_times,
    mixing_indices,
    paper_mean_velocity,
    projected_separation,
    saturation_fit_problems,
    surface_speed_mid_chord,
)
from tumbler.analysis.fits import SaturationFit
from tumbler.analysis.free_surface import free_surface
from tumbler.analysis.order_parameter import order_parameter, random_mixture_q
from tumbler.io import Trajectory, recorded_observer
from tumbler.io.frames import Frames
from tumbler.presets import Config
from tumbler.recording import OrderParameter, small_species

if TYPE_CHECKING:  # pandas is imported where a table is made: it is slow to import
    import pandas as pd

__all__ = [
    "RunSummary",
    "fit_is_reliable",
    "frame_observables",
    "layer_columns",
    "pass_time_columns",
    "q_columns",
    "q_series",
    "summarize",
    "summarize_frames",
]

#: Flow is taken as steady after this many drum revolutions, or after half the run if that is
#: shorter (the angle, layer and <v> averages).
STEADY_AFTER_REVOLUTIONS = 1.0
#: The residual's main peak is searched at periods up to this many revolutions (see spectrum.py).
MAX_PERIOD_REVOLUTIONS = 1.5
#: Frames used for the flowing-layer average (evenly spaced among the steady ones).
LAYER_FRAMES = 40
#: The pass times through the layer are read from at most this many consecutive steady frames
#: (30 s at the reproduction's 0.1 s: thousands of passes; bounds the memory for long runs).
LAYER_PASS_FRAMES = 300
#: ... and only if the frames are at most this many revolutions apart (0.2 s at 15 rpm): a pass
#: lasts about 0.6 s, so coarser frames would miss short passes and blur the others.
LAYER_PASS_MAX_INTERVAL_REVOLUTIONS = 0.05
#: The mixing indices' sample cells: columns over the drum's length (grid "2d") of this many
#: small-bead diameters across (docs/analysis.md: at 4 diameters the small-core bed reads
#: Lacey ~0.2, a random one ~1).
MIXING_CELL_DIAMETERS = 4.0
#: The mixing indices at the end of a run: the mean over the frames of its last 10 %.
MIXING_FINAL_FRACTION = 0.1
#: The indices of tumbler.analysis.mixing_indices, as the columns' stems.
MIXING_INDICES = (
    "lacey",
    "entropy",
    "nearest_neighbour",
    "radial_segregation",
    "axial_segregation",
)

_NAN = float("nan")


@dataclass
class RunSummary:
    """One run's observables (NaN where the run does not have them). Times [s], lengths [m],
    velocities [m/s], angles [deg] (``block_arc``: [rad]).

    The flowing layer (steady frames; see the module docstring for the four speeds):
    ``layer_depth`` (+ ``_std`` over frames), ``layer_length`` l (the surface chord),
    ``block_arc`` alpha (the wall arc under the bed), ``mean_velocity`` (chord average of the
    layer), ``recirculation_period`` (alpha / Omega + l / mean_velocity),
    ``surface_speed_mid_chord``, ``layer_pass_time`` (mean over ``layer_passes`` complete
    passes) and ``mean_velocity_from_period`` (the paper's <v>: l / (residual_period -
    alpha / Omega); NaN when the period is not longer than alpha / Omega).

    The mixing indices (tumbler.analysis.mixing) of a binary bed: ``<index>_start`` of the
    first frame and ``<index>_final`` averaged over the frames of the run's last 10 %, for
    ``lacey``, ``entropy``, ``nearest_neighbour``, ``radial_segregation`` and
    ``axial_segregation`` (MIXING_INDICES)."""

    status: str = ""
    n_particles: int = 0
    duration: float = _NAN
    dt: float = _NAN
    filling_fraction: float = _NAN
    packing_fraction: float = _NAN
    q_final: float = _NAN
    q_inf: float = _NAN
    q_inf_err: float = _NAN
    t_c: float = _NAN
    t_c_err: float = _NAN
    n_c: float = _NAN
    n_c_err: float = _NAN
    fit_residual_rms: float = _NAN
    fit_reliable: bool = False
    q_reference: str = ""
    q_random_start: float = _NAN
    q_final_by_f: float = _NAN
    q_inf_by_f: float = _NAN
    q_inf_by_f_err: float = _NAN
    t_c_by_f: float = _NAN
    t_c_by_f_err: float = _NAN
    residual_period: float = _NAN
    residual_period_err: float = _NAN
    angle_of_repose: float = _NAN
    angle_of_repose_std: float = _NAN
    layer_depth: float = _NAN
    layer_depth_std: float = _NAN
    layer_length: float = _NAN
    block_arc: float = _NAN
    mean_velocity: float = _NAN
    recirculation_period: float = _NAN
    surface_speed_mid_chord: float = _NAN
    layer_pass_time: float = _NAN
    layer_passes: int = 0
    mean_velocity_from_period: float = _NAN
    centroid_period: float = _NAN
    centroid_t_c: float = _NAN
    centroid_t_c_err: float = _NAN
    stretched_t_c: float = _NAN
    stretched_t_c_err: float = _NAN
    stretched_beta: float = _NAN
    stretched_beta_err: float = _NAN
    centroid_distance_final: float = _NAN
    lacey_start: float = _NAN
    lacey_final: float = _NAN
    entropy_start: float = _NAN
    entropy_final: float = _NAN
    nearest_neighbour_start: float = _NAN
    nearest_neighbour_final: float = _NAN
    radial_segregation_start: float = _NAN
    radial_segregation_final: float = _NAN
    axial_segregation_start: float = _NAN
    axial_segregation_final: float = _NAN

    def as_row(self) -> dict[str, float | int | str | bool]:
        return asdict(self)


def q_series(path: str | Path, reference: str = "bed") -> tuple[np.ndarray, np.ndarray]:
    """(t [s], q) of a run file, q with the given ``reference`` (see the module docstring): the
    recorded series, or recomputed from the frames if q was recorded with the other one.
    ValueError if it was and the file has no frame at every sample. The arrays are read-only:
    a series recomputed from the frames is kept for the next call on the unchanged file (a
    sweep summarises every finished case again each time one finishes)."""
    path = Path(path).resolve()
    stat = path.stat()
    return _q_series(str(path), stat.st_mtime_ns, stat.st_size, reference)


def q_columns(path: str | Path) -> dict[str, np.ndarray]:
    """The q(t) of a run file with both references, as table columns: ``t_s``, ``q`` (over the
    bed, see the module docstring) and ``q_by_f`` (rho_0 = N_s / (f pi R^2 L)); NaN where a
    reading cannot be had (no frame at every sample to recompute it)."""
    with Trajectory(path) as tr:
        t, _ = tr.observable("q")
    columns = {"t_s": t}
    for column, reference in (("q", "bed"), ("q_by_f", "filling_fraction")):
        try:
            columns[column] = q_series(path, reference)[1]
        except ValueError:
            columns[column] = np.full(len(t), np.nan)
    return columns


def _recorded_q(path: str | Path) -> OrderParameter | None:
    """The q observer of a run file as recorded (None: the run recorded no built-in q)."""
    try:
        observer = recorded_observer(path, "q")
    except (ValueError, KeyError):
        return None
    return observer if isinstance(observer, OrderParameter) else None


@functools.lru_cache(maxsize=64)
def _q_series(path: str, mtime_ns: int, size: int, reference: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`q_series` of the file as it is at (``mtime_ns``, ``size``): the cache key."""
    recorded = _recorded_q(path)
    with Trajectory(path) as tr:
        t, q = tr.observable("q")
        if recorded is None:
            raise ValueError("the file's q is not the built-in one: its reference is unknown")
        if recorded.reference != reference:
            frames = tr.frame_times
            if len(frames) != len(t) or not np.allclose(frames, t, rtol=0.0, atol=1e-9):
                raise ValueError(
                    f"q was recorded with reference {recorded.reference!r} and the file has no "
                    f"frame at every sample ({len(frames)} frames, {len(t)} samples): it cannot "
                    "be recomputed"
                )
            small = small_species(tr.species)
            q = np.array(
                [
                    order_parameter(
                        tr.position(k),
                        tr.radii,
                        tr.drum_radius,
                        recorded.filling_fraction,
                        recorded.n_shells,
                        small,
                        reference=reference,
                    )
                    for k in range(len(frames))
                ]
            )
    t.flags.writeable = False
    q.flags.writeable = False
    return t, q


def recorded_q_reference(path: str | Path) -> str:
    """How the file's q was recorded: "bed", "filling_fraction", or "unknown" (a q of the
    run's own)."""
    recorded = _recorded_q(path)
    return recorded.reference if recorded is not None else "unknown"


def fit_is_reliable(fit, duration: float) -> bool:
    """A saturation fit is trusted when the run covers at least two t_c and both parameters are
    known to better than half their value (``tumbler.analysis.saturation_fit_problems``)."""
    return not saturation_fit_problems(fit.q_inf, fit.t_c, fit.q_inf_err, fit.t_c_err, duration)


def summarize(path: str | Path) -> RunSummary:
    """The observables of one run file (see the module docstring)."""
    out = RunSummary()
    with Trajectory(path) as tr:
        out.status = tr.status
        out.n_particles = tr.n_particles
        info = tr.summary()
        out.dt = float(info["dt"])
        rpm = float(info["drum"]["rpm"])
        omega = rpm * 2.0 * math.pi / 60.0
        revolution = 2.0 * math.pi / abs(omega) if omega else _NAN
        if "settle" in info:
            out.filling_fraction = float(info["settle"]["filling_fraction"])
            out.packing_fraction = float(info["settle"]["packing_fraction"])
        names = tr.observable_names
        radii, species = tr.radii, tr.species
        drum_radius = tr.drum_radius
        frame_t = tr.frame_times
        t_steady = STEADY_AFTER_REVOLUTIONS * revolution if omega else 0.0
        if len(frame_t):
            t_steady = min(t_steady, 0.5 * float(frame_t[-1]))
        if "q" in names:
            try:
                t, q = q_series(path, "bed")
                out.q_reference = "bed"
            except ValueError:  # as recorded: q_reference says how
                t, q = tr.observable("q")
                out.q_reference = recorded_q_reference(path)
            out.duration = float(t[-1]) if len(t) else _NAN
            try:
                t_f, q_f = q_series(path, "filling_fraction")
            except ValueError:
                t_f, q_f = t[:0], q[:0]
            if len(q_f):
                out.q_final_by_f = float(np.mean(q_f[t_f >= t_f[-1] - 0.1 * t_f[-1]]))
            if len(t_f) >= 8:
                try:
                    fit_f = fit_saturation(t_f, q_f, warn=False)
                    out.q_inf_by_f, out.q_inf_by_f_err = fit_f.q_inf, fit_f.q_inf_err
                    out.t_c_by_f, out.t_c_by_f_err = fit_f.t_c, fit_f.t_c_err
                except (RuntimeError, ValueError):
                    pass
            _saturation_columns(t, q, omega, revolution, out)
        if "angle_of_repose" in names:
            t, angle = tr.observable("angle_of_repose")
            out.duration = float(t[-1]) if len(t) else out.duration
            _angle_columns(t, angle, t_steady, out)
        steady_frames = np.nonzero(frame_t >= t_steady)[0]
        if omega and steady_frames.size:
            pick = steady_frames[
                np.unique(np.linspace(0, steady_frames.size - 1, LAYER_FRAMES).astype(int))
            ]
            layer_columns(tr, pick, radii, drum_radius, omega, out)
            pass_time_columns(tr, steady_frames, revolution, radii, drum_radius, omega, out)
        if "q" in names and len(frame_t):
            try:
                out.q_random_start = random_mixture_q(
                    tr.position(0), radii, drum_radius, small=small_species(species)
                )
            except ValueError:  # no bed below a surface (an empty or odd first frame)
                pass
        config = Config.from_trajectory(tr)
        if config is not None and config.fill.arrangement == "split" and len(frame_t) >= 8:
            _centroid_fits(tr, species, out)
        if config is not None and len(frame_t):
            _mixing_columns(tr, radii, species, drum_radius, config.drum.length, out)
    _paper_velocity_column(omega, out)
    return out


def _saturation_columns(
    t: np.ndarray, q: np.ndarray, omega: float, revolution: float, out: RunSummary
) -> SaturationFit | None:
    """q_final (the mean over the last 10 % of the time), the saturation fit q(t) = q_inf
    (1 - exp(-t / t_c)) with its errors (8 samples at least), n_c and the residual's main
    period into ``out``; returns the fit (None: not fitted)."""
    if len(q):
        out.q_final = float(np.mean(q[t >= t[-1] - 0.1 * t[-1]]))
    if len(t) < 8:
        return None
    try:
        fit = fit_saturation(t, q, warn=False)
    except (RuntimeError, ValueError):
        return None
    out.q_inf, out.q_inf_err = fit.q_inf, fit.q_inf_err
    out.t_c, out.t_c_err = fit.t_c, fit.t_c_err
    out.fit_residual_rms = fit.residual_rms
    out.fit_reliable = fit_is_reliable(fit, out.duration)
    if omega:
        out.n_c, out.n_c_err = fit.n_c(omega), fit.n_c_err(omega)
    try:
        spec = fluctuation_spectrum(t, q, fit, max_period=MAX_PERIOD_REVOLUTIONS * revolution)
        out.residual_period = spec.dominant_period
        out.residual_period_err = spec.dominant_period_err
    except ValueError:
        pass
    return fit


def _angle_columns(t: np.ndarray, angle: np.ndarray, t_steady: float, out: RunSummary) -> None:
    """The angle of repose: the mean |slope| of the free surface from t_steady on (frames
    without a fitted surface, NaN, left out) and its scatter [deg]."""
    steady = np.abs(angle[(t >= t_steady) & np.isfinite(angle)])
    if steady.size:
        out.angle_of_repose = float(steady.mean())
        out.angle_of_repose_std = float(steady.std())


def _paper_velocity_column(omega: float, out: RunSummary) -> None:
    """The paper's <v> from the residual period and the layer's chord and arc."""
    if omega and np.isfinite(out.residual_period) and np.isfinite(out.layer_length):
        try:
            out.mean_velocity_from_period = paper_mean_velocity(
                out.residual_period, omega, out.layer_length, out.block_arc
            )
        except ValueError:  # the period is not longer than alpha / Omega: no finite <v>
            pass


def layer_columns(
    tr: Trajectory,
    pick: np.ndarray,
    radii: np.ndarray,
    drum_radius: float,
    omega: float,
    out: RunSummary,
) -> None:
    """The flowing layer of the frames ``pick``: depth, l, alpha, the chord average and the
    period it implies, and the surface speed at mid-chord (on the same fitted surfaces)."""
    depths, speeds, periods, lengths, arcs = [], [], [], [], []
    positions, velocities, surfaces = [], [], []
    for k in pick:
        pos, vel = tr.position(k), tr.velocity(k)
        try:
            layer = flowing_layer(pos, vel, radii, drum_radius, omega)
        except ValueError:
            continue
        depths.append(layer.depth)
        speeds.append(layer.mean_velocity)
        lengths.append(layer.length)
        arcs.append(layer.alpha)
        if layer.mean_velocity > 0:
            periods.append(layer.recirculation_period)
        positions.append(pos)
        velocities.append(vel)
        surfaces.append(layer.surface)
    if depths:
        out.layer_depth = float(np.mean(depths))
        out.layer_depth_std = float(np.std(depths))
        out.layer_length = float(np.mean(lengths))
        out.block_arc = float(np.mean(arcs))
        out.mean_velocity = float(np.mean(speeds))
        try:
            out.surface_speed_mid_chord = surface_speed_mid_chord(
                np.stack(positions),
                np.stack(velocities),
                radii,
                drum_radius,
                omega,
                surfaces=surfaces,
            )
        except ValueError:  # no top bead near mid-chord in any frame
            pass
    if periods:
        out.recirculation_period = float(np.mean(periods))


def pass_time_columns(
    tr: Trajectory,
    steady_frames: np.ndarray,
    revolution: float,
    radii: np.ndarray,
    drum_radius: float,
    omega: float,
    out: RunSummary,
) -> None:
    """The mean time in the layer per pass, over the first ``LAYER_PASS_FRAMES`` consecutive
    steady frames, when they are evenly spaced and close enough to resolve a pass."""
    window = steady_frames[:LAYER_PASS_FRAMES]
    if window.size < 3:
        return
    intervals = np.diff(tr.frame_times[window])
    interval = float(np.median(intervals))
    if not interval > 0 or np.any(np.abs(intervals - interval) > 1e-3 * interval):
        return  # frames missing or unevenly spaced: a pass could not be timed
    if interval > LAYER_PASS_MAX_INTERVAL_REVOLUTIONS * revolution * (1 + 1e-3):
        return
    positions = np.stack([tr.position(k) for k in window])
    velocities = np.stack([tr.velocity(k) for k in window])
    try:
        passes = layer_pass_times(positions, velocities, radii, drum_radius, omega, interval)
    except ValueError:  # a frame without a fittable surface
        return
    out.layer_passes = passes.count
    if passes.count:
        out.layer_pass_time = passes.mean


def _mixing_cell(radii: np.ndarray) -> float:
    """The mixing indices' cell [m]: MIXING_CELL_DIAMETERS small-bead diameters."""
    return MIXING_CELL_DIAMETERS * 2.0 * float(np.min(radii))


def _mixing_columns(
    tr: Trajectory,
    radii: np.ndarray,
    species: np.ndarray,
    drum_radius: float,
    drum_length: float,
    out: RunSummary,
) -> None:
    """The mixing indices (tumbler.analysis.mixing) of the first frame and, averaged, of the
    frames of the run's last 10 %: Lacey and entropy over columns of MIXING_CELL_DIAMETERS
    small-bead diameters. A bed that is not binary (one species) keeps NaN."""
    species = np.asarray(species)
    if set(np.unique(species).tolist()) != {0, 1}:
        return
    t = tr.frame_times
    last = np.nonzero(t >= t[-1] - MIXING_FINAL_FRACTION * t[-1])[0]
    cell = _mixing_cell(radii)
    for stem, frames in (("start", [0]), ("final", last.tolist())):
        try:
            values = mixing_indices(
                np.stack([tr.position(k) for k in frames]),
                species,
                radii,
                drum_radius=drum_radius,
                drum_length=drum_length,
                cell_size=cell,
                grid="2d",
            )
        except ValueError:  # too few countable cells (a tiny bed): no index
            continue
        for name in MIXING_INDICES:
            setattr(out, f"{name}_{stem}", float(np.mean(values[name])))


def _centroid_fits(tr: Trajectory, species: np.ndarray, out: RunSummary) -> None:
    """xi_c(t) of a split start, its damped and stretched cosine fits, and the final centroid
    distance (the paper's Figs. 9 and 10)."""
    t = tr.frame_times
    frames = np.stack([tr.position(k) for k in range(len(t))])
    small = np.asarray(species) == 0  # species 0: the small beads (tumbler.setup.mixtures)
    xi = projected_separation(frames, small)
    try:
        damped = fit_damped_cosine(t, xi)
        out.centroid_period = damped.period
        out.centroid_t_c, out.centroid_t_c_err = damped.t_c, damped.t_c_err
    except (RuntimeError, ValueError):
        pass
    try:
        stretched = fit_stretched_cosine(t, xi)
        out.stretched_t_c, out.stretched_t_c_err = stretched.t_c, stretched.t_c_err
        out.stretched_beta, out.stretched_beta_err = stretched.beta, stretched.beta_err
    except (RuntimeError, ValueError):
        pass
    distance = centroid_distance(frames, small)
    tail = distance[t >= 0.8 * t[-1]]
    if tail.size:
        out.centroid_distance_final = float(tail.mean())


def frame_observables(frames: Frames, cell_size: float | None = None) -> pd.DataFrame:
    """The observables of every frame of ``frames`` as a pandas DataFrame, with the functions
    a recorded run uses (``tumbler.recording``'s observers):

    - ``t_s``: time since the first frame [s] (the rotation is taken to start there), ``step``;
    - ``q``: the order parameter of Dury & Ristow (1998, "Competition of mixing and
      segregation in rotating cylinders", section 3.2), q = sum_i A_i max(rho_i - rho_0, 0) /
      q_ideal over 11 shells, rho_0 the mean density of the small beads (species 0) below
      the fitted free surface (``reference="bed"``, the q tumbler records;
      :mod:`tumbler.analysis.order_parameter`);
    - ``angle_deg``: the slope of the free surface fitted to the top beads [deg]
      (:func:`tumbler.analysis.free_surface`), the dynamic angle of repose in steady flow;
    - for a bed of species 0 and 1, the indices of
      :func:`tumbler.analysis.mixing.mixing_indices` (Lacey 1954, entropy, nearest-neighbour,
      radial, axial), one call over all frames, as the sweeps' "mixing" analysis takes them
      (columns of ``cell_size`` [m], default MIXING_CELL_DIAMETERS small-bead diameters).

    NaN where a frame has no fittable surface; the DataFrame's ``attrs`` say why a column is
    missing."""
    import pandas  # on first use: slow to import

    radii, species = frames.radii, frames.species
    small = small_species(species)
    t = frames.times - frames.times[0]
    table = pandas.DataFrame({"t_s": t})
    if frames.steps is not None:
        table["step"] = frames.steps
    q = np.full(frames.n_frames, np.nan)
    angle = np.full(frames.n_frames, np.nan)
    for k in range(frames.n_frames):
        try:
            surface = free_surface(frames.position(k), radii, frames.drum_radius)
        except ValueError:  # no bed to fit a surface to in this frame
            continue
        angle[k] = surface.angle_deg
        if small is not None:
            q[k] = order_parameter(
                frames.position(k), radii, frames.drum_radius, small=small, surface=surface
            )
    if small is not None:
        table["q"] = q
    else:
        table.attrs["q"] = "one species: q needs small (species 0) and large beads"
    table["angle_deg"] = angle
    size = _mixing_cell(radii) if cell_size is None else cell_size
    try:
        indices = mixing_indices(
            frames.positions,
            species,
            radii,
            drum_radius=frames.drum_radius,
            drum_length=frames.drum_length,
            cell_size=size,
            grid="2d",
        )
    except ValueError as err:  # not a binary bed of labels 0 and 1, cells too large...
        table.attrs["mixing"] = str(err)
    else:
        for name, values in indices.items():
            table[name] = np.asarray(values, dtype=np.float64)
        table.attrs["cell_size"] = size
    return table


def summarize_frames(
    frames: Frames, table: pd.DataFrame
) -> tuple[RunSummary, SaturationFit | None]:
    """The observables of ``frames`` as :func:`tumbler.run_summary.summarize` reports those of a
    run file, from the per-frame ``table`` of :func:`frame_observables`, and the saturation fit of
    q(t) (None: not fitted): the fit q(t) = q_inf (1 - exp(-t / t_c)) of Dury & Ristow (1998)
    with its standard errors (8 frames at least), q_final (the mean of the last 10 % of the
    time), the angle of repose (mean |slope| of the frames after STEADY_AFTER_REVOLUTIONS
    revolutions, or after half the frames' span if that is shorter) and the flowing layer of
    the steady frames (run_summary's own layer and pass-time columns, which take any source
    of frames)."""
    out = RunSummary(status=frames.status, n_particles=frames.n_particles)
    out.dt = frames.dt if frames.dt is not None else math.nan
    t = table["t_s"].to_numpy()
    out.duration = float(t[-1])
    omega = frames.omega or 0.0
    revolution = frames.revolution or math.nan
    t_steady = min(STEADY_AFTER_REVOLUTIONS * revolution, 0.5 * t[-1]) if omega else 0.0
    fit = None
    if "q" in table:
        q = table["q"].to_numpy()
        ok = np.isfinite(q)
        out.q_reference = "bed"
        fit = _saturation_columns(t[ok], q[ok], omega, revolution, out)
        try:
            out.q_random_start = random_mixture_q(
                frames.position(0),
                frames.radii,
                frames.drum_radius,
                small=small_species(frames.species),
            )
        except ValueError:
            pass
    _angle_columns(t, table["angle_deg"].to_numpy(), t_steady, out)
    steady_frames = np.nonzero(t >= t_steady)[0]
    if omega and frames.velocities is not None and steady_frames.size:
        pick = steady_frames[
            np.unique(np.linspace(0, steady_frames.size - 1, LAYER_FRAMES).astype(int))
        ]
        layer_columns(frames, pick, frames.radii, frames.drum_radius, omega, out)
        pass_time_columns(
            frames, steady_frames, revolution, frames.radii, frames.drum_radius, omega, out
        )
    _paper_velocity_column(omega, out)
    return out, fit
