"""The numbers the paper reports (Wu, Yang and Cheng: Simulation 1 and the noise table), for
side-by-side tables."""

from __future__ import annotations

# RMSE of Simulation 1 (figure-8) and of the disturbance/noise table, SI units.
# Keys match the metric names of ``metrics.json`` (``rmse.<key>``).
PAPER_RMSE: dict[str, dict[str, float]] = {
    "figure8": {
        "x_e": 0.36,
        "y_e": 0.42,
        "eta1": 0.13,
        "eta2": 0.13,
        "F_Fx_hat": 0.75,
        "F_Fy_hat": 0.25,
    },
    "noise1": {
        "x_e": 0.75,
        "y_e": 0.69,
        "eta1": 0.33,
        "eta2": 0.29,
        "F_Fx_hat": 0.88,
        "F_Fy_hat": 0.4,
    },
    "noise2": {
        "x_e": 0.77,
        "y_e": 0.82,
        "eta1": 0.52,
        "eta2": 0.6,
        "F_Fx_hat": 1.56,
        "F_Fy_hat": 1.28,
    },
    "noise3": {
        "x_e": 0.9,
        "y_e": 0.82,
        "eta1": 0.55,
        "eta2": 0.56,
        "F_Fx_hat": 1.3,
        "F_Fy_hat": 0.7,
    },
    # Real flights (the paper reports x and y tracking RMSE only).
    "S": {"x_e": 0.3176, "y_e": 0.1366},
    "U": {"x_e": 0.2835, "y_e": 0.1376},
}

UNITS: dict[str, str] = {
    "x_e": "m",
    "y_e": "m",
    "theta_e": "rad",
    "eta1": "m/s",
    "eta2": "rad/s",
    "F_Fx_hat": "N",
    "F_Fy_hat": "N",
    "leader_F_Fx_hat": "N",
    "leader_F_Fy_hat": "N",
}
