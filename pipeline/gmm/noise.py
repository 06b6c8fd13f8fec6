"""The noise floor of EM (``reg_covar``), estimated from the motion itself.

A full-covariance Gaussian fitted to a few frames can shrink along any direction the frames
happen to leave flat, and its likelihood then grows without bound: with a negligible
regulariser (``1e-6`` mm^2) BIC keeps rewarding more, smaller Gaussians until the largest K the
frames allow. The regulariser is the variance below which a direction carries no information;
it is a property of the data, not a tuning knob, so it is estimated here from the data alone
(never from the labels), by one of two estimates of how much variance cannot be resolved:

``ppca``
    The maximum-likelihood noise variance of probabilistic PCA (Tipping & Bishop, "Probabilistic
    principal component analysis", J. R. Stat. Soc. B 61(3), 1999, eq. 8):
    ``sigma^2 = (1 / (D - D')) * sum_{j > D'} lambda_j``, the mean of the eigenvalues PCA
    discards. Under that model, whose maximum-likelihood subspace is exactly the PCA the method
    keeps, the data are ``W z + mean + e`` with isotropic noise ``e ~ N(0, sigma^2 I)`` in every
    direction, the kept ones included: no component can resolve a kept direction below
    ``sigma^2``. It depends on D' and is 0 when nothing is discarded (D' = D).
``resolution``
    The measurement resolution of the motion: the variance of white noise on each variable,
    estimated from second differences (for samples ``x_t = s_t + e_t`` of a smooth signal,
    ``var(x_{t+1} - 2 x_t + x_{t-1}) = 6 var(e) + (the signal's part)``), averaged over the
    variables. The signal's part makes it an upper bound of the sensor noise: it is the
    variance that one sampling step cannot tell from noise. Independent of D'.
``ppca_or_resolution``
    The larger of the two: both are lower bounds of the variance a component cannot resolve, so
    the floor is the tighter of them. PPCA's estimate falls to 0 as D' approaches D, although
    the measurements are no more precise there; the resolution takes over.

The time coordinate has a regulariser of its own: frame indices are the sampling instants
rounded to whole frames, and a rounding error uniform on one frame has variance ``1/12``
frames^2 (:data:`TIME_QUANTISATION_VARIANCE`).
"""

from __future__ import annotations

import numpy as np

NOISE_RULES = ("ppca", "resolution", "ppca_or_resolution")

#: Variance (frames^2) of a rounding error uniform on one frame: the time coordinate's resolution.
TIME_QUANTISATION_VARIANCE = 1.0 / 12.0


def ppca_noise_variance(eigenvalues, n_dims: int) -> float:
    """Probabilistic PCA's maximum-likelihood noise variance at D' = ``n_dims``: the mean of the
    eigenvalues beyond the first ``n_dims`` (0 when none are discarded).

    ``eigenvalues`` are the sample covariance's, in decreasing order (``PCA.explained_variance_``).
    """
    lam = np.asarray(eigenvalues, dtype=np.float64)
    n_dims = int(n_dims)
    if not 0 <= n_dims <= len(lam):
        raise ValueError(f"n_dims={n_dims} must lie in [0, {len(lam)}] (the eigenvalues)")
    rest = lam[n_dims:]
    return float(max(rest.mean(), 0.0)) if len(rest) else 0.0


def resolution_noise_variance(X) -> float:
    """Mean over the variables of ``var(second difference) / 6``: white-noise variance per
    variable, an upper bound because smooth motion adds its own second differences."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] < 3:
        raise ValueError(f"the resolution needs at least 3 frames of a 2-D array, got shape {X.shape}")
    return float(np.mean(np.var(np.diff(X, n=2, axis=0), axis=0)) / 6.0)


def noise_floor(rule, eigenvalues, X, n_dims: int) -> float:
    """``reg_covar`` of the spatial variables at D' = ``n_dims``: a number is used as is;
    a rule name of :data:`NOISE_RULES` is estimated (see the module docstring)."""
    if not isinstance(rule, str):
        value = float(rule)
        if not value >= 0:
            raise ValueError(f"reg_covar must be >= 0 or one of {NOISE_RULES}, got {rule!r}")
        return value
    if rule == "ppca":
        return ppca_noise_variance(eigenvalues, n_dims)
    if rule == "resolution":
        return resolution_noise_variance(X)
    if rule == "ppca_or_resolution":
        return max(ppca_noise_variance(eigenvalues, n_dims), resolution_noise_variance(X))
    raise ValueError(f"reg_covar must be a number >= 0 or one of {NOISE_RULES}, got {rule!r}")
