"""Features of a demo log.

The contact force index (Matsuo 2009), tactile activations (Faria) and the local rate of change
of a force signal.
"""

from pbd.features.cfi import (
    CFI_NAMES,
    CFIBasis,
    CFIDecomposition,
    cfi_decomposition,
    contact_force_index,
    log_cfi,
    normal_force_cfi,
    second_moments,
)
from pbd.features.tactile import (
    LEVEL_NAMES,
    activation_levels,
    region_matrix,
    region_means,
    sliding_means,
    window_index,
    window_means,
)
from pbd.features.temporal import half_window_frames, local_slope, log_magnitude_rate

__all__ = [
    "CFI_NAMES",
    "LEVEL_NAMES",
    "CFIBasis",
    "CFIDecomposition",
    "activation_levels",
    "cfi_decomposition",
    "contact_force_index",
    "half_window_frames",
    "local_slope",
    "log_cfi",
    "log_magnitude_rate",
    "normal_force_cfi",
    "region_matrix",
    "region_means",
    "second_moments",
    "sliding_means",
    "window_index",
    "window_means",
]
