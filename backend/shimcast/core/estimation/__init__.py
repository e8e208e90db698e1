"""Estimation core: per-axis Kalman filter, due-date forecast, status, tuning, shim and friction.

Pure functions on numbers and dataclasses (no web or database imports).  Time is float days.
"""

from .forecast import STATUS_RANK, Forecast, axis_status, forecast
from .friction import (
    DailyFriction,
    FrictionRise,
    FrictionTrack,
    daily_friction_features,
    friction_rise_after,
    track_friction,
)
from .kalman import (
    Adjustment,
    AxisFilterState,
    AxisHistory,
    Reading,
    UpdateResult,
    apply_adjustment,
    history,
    merge_events,
    process_noise,
    reading_verdicts,
    replay,
    replay_with_likelihood,
    smooth_segment,
    transition,
    update,
)
from .params import (
    DEFAULT_METHOD_SIGMA_DEG,
    DEFAULT_PARAMS,
    METHODS,
    REFERENCE_TEMPERATURE_C,
    FilterParams,
)
from .prior import fleet_growth_prior
from .shim import ShimSensitivity, fit_shim_sensitivity
from .tuning import (
    ACCEL_CANDIDATES,
    band_scales_for,
    fit_accel_model,
    fit_params,
    fleet_log_likelihood,
    observed_crossings,
)

__all__ = [
    "ACCEL_CANDIDATES",
    "DEFAULT_METHOD_SIGMA_DEG",
    "DEFAULT_PARAMS",
    "METHODS",
    "REFERENCE_TEMPERATURE_C",
    "STATUS_RANK",
    "Adjustment",
    "AxisFilterState",
    "AxisHistory",
    "DailyFriction",
    "FilterParams",
    "Forecast",
    "FrictionRise",
    "FrictionTrack",
    "Reading",
    "ShimSensitivity",
    "UpdateResult",
    "apply_adjustment",
    "axis_status",
    "band_scales_for",
    "daily_friction_features",
    "fit_accel_model",
    "fit_params",
    "fit_shim_sensitivity",
    "fleet_growth_prior",
    "fleet_log_likelihood",
    "forecast",
    "friction_rise_after",
    "history",
    "merge_events",
    "observed_crossings",
    "process_noise",
    "reading_verdicts",
    "replay",
    "replay_with_likelihood",
    "smooth_segment",
    "track_friction",
    "transition",
    "update",
]
