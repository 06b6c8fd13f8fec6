"""The BIC of the paper (eq. 3-4), the most components the frames allow, and the K search.

K search strategies (per D'):

- ``"exhaustive"``: every K of ``[k_min, k_max]``.
- ``"coarse_to_fine"`` (heuristic): K on an evenly spaced coarse grid of ``coarse_points``
  values (both ends included, spacing ``s``), then every K within ``s`` of the best coarse K.
  It returns the exhaustive argmin whenever the BIC curve has no minimum lower than the best
  coarse value more than one coarse step away from it; that is an assumption, not a proof
  (EM's BIC curves are not convex), so the benchmark checks it against the exhaustive grid.

Both strategies also apply the provable stop of :func:`loglik_upper_bound`: K values whose
penalty alone already exceeds the best BIC plus twice the largest log-likelihood any
``reg_covar``-regularised mixture can reach are skipped, because they cannot win.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np


STRATEGIES = ("exhaustive", "coarse_to_fine")


def n_parameters(n_components: int, n_features: int) -> int:
    """Free parameters of a full-covariance mixture: the paper's eq. 4 with ``n_features = D'+1``.

    ``K d (d+1)/2`` covariance entries + ``K d`` mean entries + ``K - 1`` weights; with
    ``d = D' + 1`` this is ``K (D'+1)(D'+2)/2 + (K-1) + K (D'+1)``.
    """
    k, d = int(n_components), int(n_features)
    return k * d * (d + 1) // 2 + k * d + (k - 1)


def bic(log_likelihood: float, n_components: int, n_features: int, n_samples: int) -> float:
    """The paper's eq. 3: ``-2 log L + n_p log N``."""
    return -2.0 * float(log_likelihood) + n_parameters(n_components, n_features) * math.log(n_samples)


def loglik_upper_bound(n_samples: int, n_features: int, reg_covar) -> float:
    """Largest total log-likelihood any mixture with every covariance ``>= diag(reg_covar)`` can reach.

    ``reg_covar`` is one number or one per feature. ``Sigma = S + diag(r)`` with ``S`` positive
    semi-definite has ``det(Sigma) >= prod(r)``, so every component density is at most
    ``(2 pi)^{-d/2} det(Sigma)^{-1/2} <= prod_j (2 pi r_j)^{-1/2}``,
    and so is any mixture of them, at every sample. The bound holds for every K, so
    ``BIC(K) >= -2 * bound + n_p(K) log N``, and once the right side exceeds the best BIC found,
    no larger K can win (the penalty grows with K). It is loose: it credits every sample with a
    collapsed component of its own. ``inf`` when any ``reg_covar`` is 0 (no stop is provable).
    """
    reg = np.broadcast_to(np.asarray(reg_covar, dtype=np.float64), (int(n_features),))
    if np.any(reg <= 0):
        return math.inf
    return float(-0.5 * n_samples * np.sum(np.log(2 * math.pi * reg)))


def loglik_upper_bound_timed(n_samples: int, reg_covar, time_spacing: float = 1.0) -> float:
    """A tighter bound of the same kind when column 0 is time sampled once per frame,
    ``t_n = n * time_spacing`` (the paper's ``[t, Psi']``), ``reg_covar = [r_t, r_1, ..., r_D']``.

    Proof. Write each component as its time marginal times its conditional:
    ``N(t, psi) = N(t; mu_t, s^2) N(psi | t)``. The conditional covariance is the Schur complement
    of the time block; ``Sigma = A + diag(r)`` with ``A`` positive semi-definite makes it that of
    ``A + diag(r_t, 0)`` plus ``diag(r_1..r_D')``, hence ``>= diag(r_1..r_D')``, and the
    conditional density is at most ``c = prod_j (2 pi r_j)^{-1/2}``. So the mixture density at a
    sample is at most ``c * m(t_n)`` with ``m`` the mixture of the time marginals. By Jensen,
    ``sum_n log m(t_n) <= N log(mean_n m(t_n))``; and for each (unimodal) marginal, the sum over an
    evenly spaced grid is at most the integral over the spacing plus the peak,
    ``sum_n N(t_n; mu, s^2) <= 1 / spacing + (2 pi s^2)^{-1/2}``, with ``s^2 >= r_t``, which holds
    for the mixture too. Hence ``log L <= N log((1/spacing + (2 pi r_t)^{-1/2}) / N) + N log c``.
    The time part costs ``log N`` per frame instead of ``-log(2 pi r_t) / 2``: the time marginals
    must spread over all N frames, which the bound of :func:`loglik_upper_bound` ignores.
    ``inf`` when any spatial ``r_j`` is 0 (no stop is provable).
    """
    reg = np.asarray(reg_covar, dtype=np.float64).reshape(-1)
    if len(reg) < 2 or np.any(reg[1:] <= 0) or not time_spacing > 0:
        return math.inf
    peak = math.inf if reg[0] <= 0 else (2 * math.pi * reg[0]) ** -0.5
    if math.isinf(peak):
        return math.inf
    return float(n_samples * math.log((1.0 / time_spacing + peak) / n_samples)
                 - 0.5 * n_samples * np.sum(np.log(2 * math.pi * reg[1:])))


def max_components(n_samples: int, n_dims: int) -> int:
    """The most Gaussians the frames allow at D' = ``n_dims``: ``floor(N / (D' + 2))``.

    A component's sample covariance over the ``D'+1`` variables ``[t, Psi']`` is singular with
    fewer than ``D'+2`` frames, and then only ``reg_covar`` keeps it invertible: its likelihood
    would measure the regulariser, not the motion. The time-based initialisation gives each
    component ``N/K`` frames, hence the cap.
    """
    return max(1, n_samples // (n_dims + 2))


def coarse_grid(k_min: int, k_max: int, coarse_points: int) -> tuple[list[int], int]:
    """Evenly spaced K values from ``k_min`` to ``k_max`` (both included) and their spacing."""
    span = k_max - k_min
    if span <= 0:
        return [k_min], 1
    step = max(1, math.ceil(span / max(1, coarse_points - 1)))
    grid = list(range(k_min, k_max + 1, step))
    if grid[-1] != k_max:
        grid.append(k_max)
    return grid, step


def search_k(
    bic_of: Callable[[int], float],
    k_min: int,
    k_max: int,
    *,
    strategy: str = "coarse_to_fine",
    coarse_points: int = 16,
    penalty_floor: Callable[[int], float] | None = None,
) -> dict[int, float]:
    """BIC of every K the strategy tries; the BIC-optimal K is the argmin of the result.

    Parameters
    ----------
    bic_of : callable
        ``K -> BIC`` (fits a mixture).
    k_min, k_max : int
        The K range, both included.
    strategy : {"exhaustive", "coarse_to_fine"}
        See the module docstring.
    coarse_points : int
        Size of the coarse grid (``coarse_to_fine``).
    penalty_floor : callable, optional
        ``K -> lower bound of BIC(K)`` that grows with K (e.g. ``-2 * loglik_upper_bound +
        n_p(K) log N``); K values whose floor is above the best BIC so far are skipped.

    Returns
    -------
    dict
        ``{K: BIC}`` in the order tried.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"k_search must be one of {STRATEGIES}, got {strategy!r}")
    if k_min > k_max:
        raise ValueError(f"empty K range [{k_min}, {k_max}]")
    tried: dict[int, float] = {}

    def visit(ks):
        for k in ks:
            if k in tried:
                continue
            if tried and penalty_floor is not None and penalty_floor(k) >= min(tried.values()):
                continue  # provably cannot beat the best BIC found (see loglik_upper_bound)
            tried[k] = bic_of(k)

    if strategy == "exhaustive":
        visit(range(k_min, k_max + 1))
        return tried
    grid, step = coarse_grid(k_min, k_max, coarse_points)
    visit(grid)
    best = min(tried, key=lambda k: (tried[k], k))
    visit(range(max(k_min, best - step + 1), min(k_max, best + step - 1) + 1))
    return tried
