"""The observation vector, one compiled function for the single env (one row) and the batched env (N rows).

Each row is built from the signals the observation shows (true or measured), the reference and its
preview, and is clipped to the observation space (the table in ``pump_cylinder_env.py``)::

    [x/stroke, v/V_SCALE, p_A/P_SCALE, p_B/P_SCALE, p_acc/PACC_SCALE, ω/ω_max, x_ref/stroke,
     clip(v_ref, ±v_reach)/V_SCALE, (x_ref(t + τ_j) − x_ref)/PREVIEW_SCALE for each preview τ_j,
     (x_ref − x)/ERROR_SCALE]

The preview interpolates the reference grid as ``np.interp`` does (same formula, same result).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .sensors import SIGNALS

# observation scales (physical value / scale is about unit range)
V_SCALE = 0.3        # m/s, near the top speed of the cylinder
P_SCALE = 25.0e6     # Pa, about the relief pressure
PACC_SCALE = 2.0e6   # Pa, accumulator working range
PREVIEW_SCALE = 0.05  # m
ERROR_SCALE = 0.01   # m

# columns of the signal rows passed to observe(): the measurable signals, then the reference and the time
SIGNAL_COLUMNS = SIGNALS + ("x_ref", "v_ref", "t")
# columns of the constant rows: stroke m, top motor speed rad/s, reachable rod speed m/s
CONSTANT_COLUMNS = ("stroke", "max_motor_speed", "v_reach")


@njit(cache=True)
def _interp(tq, grid, fp):
    """np.interp(tq, grid, fp) for increasing grid: the same formula, so the same float."""
    m = grid.size
    if tq >= grid[m - 1]:
        return fp[m - 1]
    if tq <= grid[0]:
        return fp[0]
    j = np.searchsorted(grid, tq, side="right") - 1
    return (fp[j + 1] - fp[j]) / (grid[j + 1] - grid[j]) * (tq - grid[j]) + fp[j]


@njit(cache=True)
def observe(signals, constants, t_grid, x_ref_grid, preview, low, high):
    """Observations (N, 9 + len(preview)) float32 from signal rows (N, 9; ``SIGNAL_COLUMNS``, SI), constant
    rows (N, 3; ``CONSTANT_COLUMNS``), the reference grid t_grid (s) with each row's reference x_ref_grid
    (N, len(t_grid), m), the preview times (s) and the bounds of the observation space."""
    n, n_pre = signals.shape[0], preview.size
    d = 9 + n_pre
    obs = np.empty((n, d), dtype=np.float32)
    row = np.empty(d)
    for i in range(n):
        s, c = signals[i], constants[i]
        x, v, pa, pb, pacc, w, x_ref, v_ref, t = s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8]
        stroke, w_max, v_reach = c[0], c[1], c[2]
        row[0], row[1], row[2], row[3] = x / stroke, v / V_SCALE, pa / P_SCALE, pb / P_SCALE
        row[4], row[5] = pacc / PACC_SCALE, w / w_max
        row[6], row[7] = x_ref / stroke, min(max(v_ref, -v_reach), v_reach) / V_SCALE
        for j in range(n_pre):
            row[8 + j] = (_interp(t + preview[j], t_grid, x_ref_grid[i]) - x_ref) / PREVIEW_SCALE
        row[d - 1] = (x_ref - x) / ERROR_SCALE
        for j in range(d):
            obs[i, j] = min(max(np.float32(row[j]), low[j]), high[j])
    return obs
