"""Vectorised expectation-maximisation for full-covariance Gaussian mixtures.

The algorithm is scikit-learn's ``GaussianMixture(covariance_type="full")`` step for step (same
M-step with ``reg_covar`` added to every covariance diagonal, same convergence test on the change
of the mean log-likelihood, same choice of the best of ``n_init`` runs, same final E-step), so a
fit started from the same initial parameters reaches the same fixed point; what differs is that
every component is handled at once with batched BLAS/LAPACK calls instead of a Python loop over
components, which is what makes the many small fits of a BIC sweep cheap.

Initialisations:

- ``"time"``: equal time bins, as in Calinon's pbdlib (``init_GMM_timeBased``): the frames are
  cut into ``K`` bins of equal duration along the time column and each bin gives one component
  (its share of the frames, its mean, its covariance + ``reg_covar``). Deterministic.
- ``"kmeans"``: hard labels of ``sklearn.cluster.KMeans(n_init=1, random_state=...)``, exactly as
  scikit-learn's ``init_params="kmeans"`` (same random stream, hence the same labels).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

INITS = ("time", "kmeans")

#: scikit-learn adds this to every component's responsibility mass so empty components do not divide by 0.
_MASS_FLOOR = 10 * np.finfo(np.float64).eps
_LOG_2PI = np.log(2 * np.pi)


class CovarianceError(ValueError):
    """A component covariance is not positive definite even after ``reg_covar``."""


@dataclass
class MixtureFit:
    """A fitted full-covariance Gaussian mixture and how the fit went.

    Attributes
    ----------
    weights : ndarray (K,)
    means : ndarray (K, d)
    covariances : ndarray (K, d, d)
    log_likelihood : float
        Total log-likelihood of the data under the final parameters (the one BIC uses).
    n_iter : int
    converged : bool
    responsibilities : ndarray (N, K)
        Posterior of every component for every sample under the final parameters.
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    log_likelihood: float
    n_iter: int
    converged: bool
    responsibilities: np.ndarray = field(repr=False)

    @property
    def n_components(self) -> int:
        return len(self.weights)


class PackedData:
    """The data, centred, with its packed second-order monomials, reused by every EM iteration.

    EM is translation-equivariant, so fitting the centred data and shifting the means back gives
    the same mixture; centring keeps the second-moment formulas below accurate. With
    ``x x^T`` stored as its ``d(d+1)/2`` upper-triangle entries, both the Mahalanobis distances
    of every sample to every component (E-step) and every component's second moments (M-step)
    are one matrix product each, instead of a Python loop over components.
    """

    def __init__(self, X: np.ndarray):
        self.offset = X.mean(axis=0)
        self.X = X - self.offset
        self.n_samples, self.n_features = X.shape
        self.rows, self.cols = np.triu_indices(self.n_features)
        self.monomials = self.X[:, self.rows] * self.X[:, self.cols]
        # Off-diagonal entries appear twice in x^T P x.
        self.multiplicity = np.where(self.rows == self.cols, 1.0, 2.0)


def cholesky_factors(covariances: np.ndarray):
    """Lower Cholesky factors of a stack of covariances, with a clear error when one is not PD."""
    try:
        return np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError as exc:
        eig = np.linalg.eigvalsh(covariances).min(axis=1)
        bad = np.flatnonzero(eig <= 0)
        raise CovarianceError(
            f"component(s) {bad.tolist()} have a covariance that is not positive definite "
            f"(smallest eigenvalue {eig.min():.3g}) even after reg_covar: increase reg_covar, "
            "decrease the number of components, or check the data for repeated frames"
        ) from exc


def precision_cholesky(covariances: np.ndarray):
    """Upper-triangular ``U`` with ``inv(Sigma) = U U^T`` (scikit-learn's convention) and ``log det Sigma``.

    Going through the Cholesky factor keeps the Mahalanobis distances backward-stable even for
    the badly conditioned covariances of near-degenerate components (an explicit inverse does not).
    """
    lower = cholesky_factors(covariances)
    # Batched LAPACK inverse of the factor (scipy's solve_triangular loops over the stack in Python).
    upper = np.swapaxes(np.tril(np.linalg.inv(lower)), -1, -2)
    log_det = 2.0 * np.log(np.diagonal(lower, axis1=-2, axis2=-1)).sum(axis=-1)
    return upper, log_det


def log_gaussian_density(data: PackedData, means: np.ndarray, covariances: np.ndarray) -> np.ndarray:
    """``log N(x_n | mu_k, Sigma_k)`` for every sample and component, shape (N, K).

    ``means`` are in the centred coordinates of ``data``. Distances are computed as
    ``|U_k^T (x_n - mu_k)|^2`` like scikit-learn, not by expanding the quadratic form, which
    cancels catastrophically when a component is nearly degenerate. The products ``x_n U_k`` of
    every component come from one matrix product ``X [U_1 ... U_K]`` (N x d times d x Kd): the
    same sums as a batched product per component, laid out so that BLAS sees one large matrix.
    The shift by ``mu_k U_k`` is done in place and the squares are summed by one ``einsum``
    over the d entries of each (sample, component) pair: summing a short trailing axis with
    ``square(y).sum(axis=-1)`` costs several times more at the small D' of the sweep.
    """
    upper, log_det = precision_cholesky(covariances)
    k, d = means.shape
    stacked = np.swapaxes(upper, 0, 1).reshape(d, k * d)  # column k*d + j = column j of U_k
    y = data.X @ stacked
    y -= np.einsum("ki,kij->kj", means, upper).reshape(-1)
    y = y.reshape(data.n_samples, k, d)
    maha = np.einsum("nkd,nkd->nk", y, y)
    return -0.5 * (data.n_features * _LOG_2PI + log_det + maha)


#: ``exp(x)`` is exactly 0.0 in float64 for every ``x < -745.14`` (below half the smallest
#: subnormal), so exponentials of arguments below this are not computed: the result is the same
#: bit for bit. In a time-indexed mixture most (frame, Gaussian) pairs are that far apart.
_EXP_ZERO_BELOW = -746.0


def _e_step(data: PackedData, weights, means, covariances):
    """Per-sample log-likelihood (N,), weighted log-densities and responsibilities (N, K).

    The row-wise log-sum-exp is stable (the row maximum is factored out), and its exponentials
    give the responsibilities too, so the N x K exponentials are computed once per iteration,
    and only where they are not exactly 0 (:data:`_EXP_ZERO_BELOW`).
    """
    weighted = log_gaussian_density(data, means, covariances) + np.log(weights)
    top = weighted.max(axis=1, keepdims=True)
    shifted = weighted - top
    p = np.zeros_like(shifted)
    np.exp(shifted, out=p, where=shifted >= _EXP_ZERO_BELOW)
    total = p.sum(axis=1, keepdims=True)  # >= 1: the maximum's term is exp(0)
    log_norm = np.log(total) + top
    p /= total
    return log_norm[:, 0], weighted, p


def e_step(data: PackedData, weights, means, covariances):
    """Mean log-likelihood and log-responsibilities (N, K)."""
    log_norm, weighted, _ = _e_step(data, weights, means, covariances)
    return float(log_norm.mean()), weighted - log_norm[:, None]


def m_step(data: PackedData, resp, reg_covar):
    """Weights, means (centred coordinates) and regularised covariances from responsibilities."""
    mass = resp.sum(axis=0) + _MASS_FLOOR
    means = (resp.T @ data.X) / mass[:, None]
    second = (resp.T @ data.monomials) / mass[:, None]
    packed_cov = second - means[:, data.rows] * means[:, data.cols]
    d = data.n_features
    covariances = np.empty((len(mass), d, d))
    covariances[:, data.rows, data.cols] = packed_cov
    covariances[:, data.cols, data.rows] = packed_cov
    idx = np.arange(d)
    covariances[:, idx, idx] += reg_covar
    return mass / mass.sum(), means, covariances


def time_based_responsibilities(t: np.ndarray, n_components: int) -> np.ndarray:
    """Hard responsibilities of ``K`` equal-duration time bins (pbdlib's ``init_GMM_timeBased``).

    Bin edges are ``linspace(min t, max t, K + 1)``; the last bin is closed on the right.
    """
    t = np.asarray(t, dtype=np.float64)
    edges = np.linspace(t.min(), t.max(), n_components + 1)
    label = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n_components - 1)
    resp = np.zeros((len(t), n_components))
    resp[np.arange(len(t)), label] = 1.0
    return resp


def kmeans_responsibilities(X: np.ndarray, n_components: int, random_state) -> np.ndarray:
    """Hard responsibilities of one k-means run (scikit-learn's ``init_params="kmeans"``)."""
    from sklearn.cluster import KMeans

    label = KMeans(n_clusters=n_components, n_init=1, random_state=random_state).fit(X).labels_
    resp = np.zeros((len(X), n_components))
    resp[np.arange(len(X)), label] = 1.0
    return resp


def initial_parameters(data: PackedData, n_components, *, init="time", reg_covar=1e-6, time_column=0,
                       random_state=None):
    """Initial weights, means (centred coordinates) and covariances (see the module docstring)."""
    if init == "time":
        resp = time_based_responsibilities(data.X[:, time_column], n_components)
    elif init == "kmeans":
        resp = kmeans_responsibilities(data.X, n_components, random_state)
    else:
        raise ValueError(f"init must be one of {INITS}, got {init!r}")
    return m_step(data, resp, reg_covar)


#: float64 arrays of N x K that one EM iteration holds at its peak, beyond the N x K x d products:
#: the Mahalanobis distances, two temporaries of the log-density, and the previous iteration's
#: responsibilities (:func:`log_gaussian_density`, :func:`_e_step`, :func:`fit_mixture`).
_PEAK_NK_ARRAYS = 4


def fit_peak_bytes(n_samples: int, n_features: int, n_components: int) -> int:
    """The most memory one :func:`fit_mixture` call holds at once, in bytes, data included.

    The E-step's products ``X [U_1 ... U_K]`` are ``N x K x d`` float64 (the largest array of a
    fit), alive with :data:`_PEAK_NK_ARRAYS` arrays of ``N x K``; the :class:`PackedData` holds
    ``N x d`` centred samples and ``N x d(d+1)/2`` monomials; the parameters are ``K x d x d``
    (covariances, their factors and inverses). Checked against measured peaks by
    benchmarks/bench_memory.py.
    """
    n, d, k = int(n_samples), int(n_features), int(n_components)
    per_sample = k * (d + _PEAK_NK_ARRAYS) + 2 * d + d * (d + 1) // 2
    return 8 * (n * per_sample + 4 * k * d * d)


def fit_mixture(
    X,
    n_components: int,
    *,
    init: str = "time",
    reg_covar: float = 1e-6,
    tol: float = 1e-3,
    max_iter: int = 100,
    n_init: int = 1,
    random_state=None,
    time_column: int = 0,
) -> MixtureFit:
    """Fit a full-covariance Gaussian mixture by EM.

    Parameters
    ----------
    X : ndarray (N, d) or PackedData
        The samples; pass a :class:`PackedData` to reuse its monomials across many fits.
    n_components : int
        ``K``; must not exceed ``N``.
    init : {"time", "kmeans"}
        See the module docstring. ``"time"`` is deterministic, so ``n_init > 1`` repeats it
        identically and only costs time.
    reg_covar : float or ndarray (d,)
        Added to every covariance diagonal (units of the data squared) so covariances stay
        positive definite when a component collapses on a few samples: one number for every
        feature, or one per feature (the time column has its own unit; see
        :mod:`pipeline.gmm.noise`).
    tol : float
        Convergence when the mean log-likelihood per sample changes by less than this.
    max_iter, n_init : int
    random_state : int, RandomState or None
        Seeds k-means (``init="kmeans"``); one stream is drawn from for all ``n_init`` runs,
        as scikit-learn does.
    time_column : int
        Column of ``X`` holding time (for ``init="time"``).

    Returns
    -------
    MixtureFit
    """
    from sklearn.utils import check_random_state

    data = X if isinstance(X, PackedData) else PackedData(np.asarray(X, dtype=np.float64))
    n = data.n_samples
    if n_components < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    if n_components > n:
        raise ValueError(f"n_components={n_components} exceeds the {n} samples: every component needs a sample")
    reg = np.asarray(reg_covar, dtype=np.float64)
    if reg.ndim > 1 or (reg.ndim == 1 and len(reg) != data.n_features) or not np.all(reg >= 0):
        raise ValueError(f"reg_covar must be >= 0, one number or one per feature ({data.n_features}), got {reg_covar}")
    reg_covar = float(reg) if reg.ndim == 0 else reg
    rng = check_random_state(random_state)
    best = None
    for _ in range(max(1, int(n_init))):
        weights, means, covs = initial_parameters(
            data, n_components, init=init, reg_covar=reg_covar, time_column=time_column, random_state=rng
        )
        lower_bound, converged, n_iter = -np.inf, False, 0
        for n_iter in range(1, max_iter + 1):
            previous = lower_bound
            log_norm, _, resp = _e_step(data, weights, means, covs)
            lower_bound = float(log_norm.mean())
            weights, means, covs = m_step(data, resp, reg_covar)
            if abs(lower_bound - previous) < tol:
                converged = True
                break
        if best is None or lower_bound > best[0]:
            best = (lower_bound, weights, means, covs, n_iter, converged)
    _, weights, means, covs, n_iter, converged = best
    log_norm, _, resp = _e_step(data, weights, means, covs)
    mean_loglik = float(log_norm.mean())
    return MixtureFit(
        weights=weights,
        means=means + data.offset,
        covariances=covs,
        log_likelihood=mean_loglik * n,
        n_iter=n_iter,
        converged=converged,
        responsibilities=resp,
    )
