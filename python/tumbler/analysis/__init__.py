"""Analysis of drum runs: the observables and fits of Dury & Ristow (1998), section 4.

Pure numpy/scipy/matplotlib, independent of the engine: every function takes arrays (SI units;
drum axis z through x = y = 0, gravity along -y, cross-section in the x-y plane). Where to look:

- :mod:`~tumbler.analysis.order_parameter`: the order parameter q and the shell profiles
- :mod:`~tumbler.analysis.free_surface`: the fitted free surface and the angle of repose
- :mod:`~tumbler.analysis.flowing_layer`: layer depth, its speeds and pass times, the paper's
  <v> from the period, l, recirculation period, Froude numbers
- :mod:`~tumbler.analysis.fits`: saturation, damped and stretched cosine, size-ratio fits
- :mod:`~tumbler.analysis.spectrum`: the fluctuation spectrum of q(t)
- :mod:`~tumbler.analysis.centroids`: xi_c(t) and the centroid distance d(t)
- :mod:`~tumbler.analysis.coarse_graining`: continuum fields (solid fraction, concentration,
  velocity, granular temperature) on the cross-section, as xarray Datasets
- :mod:`~tumbler.analysis.mixing`: Lacey, entropy, unlike-neighbour, radial and axial mixing
  indices
- :mod:`~tumbler.analysis.regions`: counts and centres of mass per species in named regions
- :mod:`~tumbler.analysis.plots`: one matplotlib figure per paper figure

See docs/analysis.md for the equations and the decisions taken where the paper is silent.
"""

from tumbler.analysis.centroids import centroid_distance, centroids, projected_separation
from tumbler.analysis.coarse_graining import coarse_grain, solid_fraction_surface
from tumbler.analysis.fits import (
    PHI_T,
    DampedCosineFit,
    FitWarning,
    SaturationFit,
    SizeRatioFit,
    StretchedCosineFit,
    damped_cosine,
    fit_damped_cosine,
    fit_saturation,
    fit_size_ratio,
    fit_stretched_cosine,
    saturation,
    saturation_fit_problems,
    stretched_cosine,
)
from tumbler.analysis.flowing_layer import (
    FlowingLayer,
    LayerPasses,
    LayerProfile,
    flowing_layer,
    froude_number,
    layer_pass_times,
    layer_profile,
    paper_mean_velocity,
    recirculation_period,
    rotational_froude_number,
    surface_speed_mid_chord,
    wall_layer_speed_ratio,
)
from tumbler.analysis.free_surface import FreeSurface, disk_area_below, free_surface
from tumbler.analysis.mixing import (
    LaceyIndex,
    axial_segregation_index,
    entropy_index,
    lacey_index,
    mixing_indices,
    nearest_neighbour_index,
    radial_segregation_index,
)
from tumbler.analysis.order_parameter import (
    OrderParameter,
    ShellProfiles,
    order_parameter,
    random_mixture_q,
    shell_profiles,
)
from tumbler.analysis.regions import (
    AngularSector,
    Box,
    HalfSpace,
    Intersection,
    Region,
    dosta_zones,
    region_counts,
    region_from_dict,
    region_table,
    species_centres_of_mass,
)
from tumbler.analysis.spectrum import FluctuationSpectrum, fluctuation_spectrum

__all__ = [
    "LaceyIndex",
    "axial_segregation_index",
    "entropy_index",
    "lacey_index",
    "mixing_indices",
    "nearest_neighbour_index",
    "radial_segregation_index",
    "LayerProfile",
    "coarse_grain",
    "layer_profile",
    "solid_fraction_surface",
    "AngularSector",
    "Box",
    "HalfSpace",
    "Intersection",
    "Region",
    "dosta_zones",
    "region_counts",
    "region_table",
    "region_from_dict",
    "species_centres_of_mass",
    "PHI_T",
    "DampedCosineFit",
    "FitWarning",
    "FlowingLayer",
    "FluctuationSpectrum",
    "FreeSurface",
    "LayerPasses",
    "OrderParameter",
    "SaturationFit",
    "ShellProfiles",
    "SizeRatioFit",
    "StretchedCosineFit",
    "centroid_distance",
    "centroids",
    "damped_cosine",
    "disk_area_below",
    "fit_damped_cosine",
    "fit_saturation",
    "fit_size_ratio",
    "fit_stretched_cosine",
    "flowing_layer",
    "fluctuation_spectrum",
    "free_surface",
    "froude_number",
    "layer_pass_times",
    "order_parameter",
    "paper_mean_velocity",
    "random_mixture_q",
    "projected_separation",
    "recirculation_period",
    "rotational_froude_number",
    "saturation",
    "saturation_fit_problems",
    "shell_profiles",
    "stretched_cosine",
    "surface_speed_mid_chord",
    "wall_layer_speed_ratio",
]
