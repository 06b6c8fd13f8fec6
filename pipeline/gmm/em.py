"""Vectorised expectation-maximisation for full-covariance Gaussian mixtures.

The algorithm is scikit-learn's ``GaussianMixture(covariance_type="full")`` step for step (same
M-step with ``reg_covar`` added to every covariance diagonal, same convergence test on the change
of the mean log-likelihood, same choice of the best of ``n_init`` runs, same final E-step), so a
fit started from the same initial parameters reaches the same fixed point; what differs is that
every component is handled at once with batched BLAS/LAPACK calls instead of a Python loop over
components, which is what makes the many small fits of a BIC sweep cheap.

By default the E- and M-steps are time-local (:func:`_local_e_step`, :func:`_local_m_step`): the
Gaussians of ``[t, Psi']`` are local in time, and a (frame, Gaussian) pair whose density is
provably too small to change the frame's sum in float64 is not computed (its responsibility
would be exactly 0.0); ``fit_mixture(time_local=False)`` is the dense reference, which every
result equals up to the order BLAS sums the products in (same iterations, log-likelihoods
within 1e-12 relative; tests/test_em_local.py).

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
    upper = np.swapaxes(_triangular_inverses(lower), -1, -2)
    log_det = 2.0 * np.log(np.diagonal(lower, axis1=-2, axis2=-1)).sum(axis=-1)
    return upper, log_det


#: From this many variables on, each factor is inverted as a triangle (LAPACK ``trtri``, ``d^3/3``
#: flops) in a loop over the stack; below, numpy's batched general inverse (an LU solve, ``~8/3 d^3``
#: flops) costs less than the loop's calls.
_TRIANGULAR_INVERSE_FROM = 9


def _triangular_inverses(lower: np.ndarray) -> np.ndarray:
    """The inverses of a stack of lower-triangular factors (lower-triangular themselves)."""
    if lower.shape[-1] < _TRIANGULAR_INVERSE_FROM:
        return np.tril(np.linalg.inv(lower))  # batched LAPACK (scipy's triangular routines take one matrix)
    from scipy.linalg.lapack import dtrtri

    out = np.empty_like(lower)
    for j, factor in enumerate(lower):
        out[j], info = dtrtri(factor, lower=1)
        if info != 0:  # a zero on the diagonal: cholesky_factors has already refused it
            raise CovarianceError(f"component {j} has a singular Cholesky factor (LAPACK trtri info={info})")
    return np.tril(out)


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
    return _log_density_block(data.X, _stacked(upper), _shifts(means, upper), log_det, data.n_features)


def _stacked(upper: np.ndarray) -> np.ndarray:
    """``[U_1 ... U_K]`` as one d x Kd matrix: column ``k*d + j`` is column ``j`` of ``U_k``."""
    k, d, _ = upper.shape
    return np.swapaxes(upper, 0, 1).reshape(d, k * d)


def _shifts(means: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``mu_k U_k`` of every component, flat (Kd,) in the column order of :func:`_stacked`."""
    return np.einsum("ki,kij->kj", means, upper).reshape(-1)


def _log_density_block(X, stacked, shift, log_det, n_features) -> np.ndarray:
    """Log-densities of the rows ``X`` under the components whose columns ``stacked`` and
    ``shift`` hold (see :func:`log_gaussian_density`), one matrix product; shape (rows, K)."""
    n, k = len(X), len(log_det)
    y = X @ stacked
    y -= shift
    y = y.reshape(n, k, -1)
    maha = np.einsum("nkd,nkd->nk", y, y)
    return -0.5 * (n_features * _LOG_2PI + log_det + maha)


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
    return _normalise(log_gaussian_density(data, means, covariances) + np.log(weights))


def _normalise(weighted):
    """Row-wise log-sum-exp of the weighted log-densities and the responsibilities (see :func:`_e_step`)."""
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
    return _parameters(data, mass, resp.T @ data.X, resp.T @ data.monomials, reg_covar)


def _parameters(data: PackedData, mass, sum_x, sum_monomials, reg_covar):
    """The M-step from the responsibility-weighted sums: ``mass`` (K,), ``sum_n r_nk x_n`` (K, d)
    and ``sum_n r_nk x_n x_n^T`` packed (K, d(d+1)/2)."""
    means = sum_x / mass[:, None]
    second = sum_monomials / mass[:, None]
    packed_cov = second - means[:, data.rows] * means[:, data.cols]
    d = data.n_features
    covariances = np.empty((len(mass), d, d))
    covariances[:, data.rows, data.cols] = packed_cov
    covariances[:, data.cols, data.rows] = packed_cov
    idx = np.arange(d)
    covariances[:, idx, idx] += reg_covar
    return mass / mass.sum(), means, covariances


# -- time-local EM ------------------------------------------------------------------------------------
#: Frames per block of the time-local path. The frames of a block share one contiguous range of
#: Gaussians (sorted by mean time) that they can see, and each block is one matrix product.
_BLOCK_FRAMES = 64
#: Nats kept between a skipped pair's bound and the exp underflow (:data:`_EXP_ZERO_BELOW`).
_SKIP_MARGIN = 256.0
#: Skip a pair only if its bound is this far below the frame's largest weighted log-density.
_SKIP_BELOW = _EXP_ZERO_BELOW - _SKIP_MARGIN
#: The first guess of a block's range also takes the Gaussians this many nats below the block's
#: best bound, so that the range rarely has to be widened (it is widened when it has to).
_BAND_GUESS = 64.0
#: The dense path is taken unless the pairs the bands skip save more than the blocks cost. On
#: one core of the machine the sweep was profiled on, a pair of the dense path costs about
#: ``0.1 d^2 + 15`` ns (the ``d x d`` products and the exponential, sums and divisions of its
#: responsibility) and a block of the time-local path about 60 us (its calls), so with few
#: Gaussians or few variables the dense path is faster and is taken; either way the results
#: are the same (only the time differs).
_PAIR_NS = (0.1, 15.0)
_BLOCK_NS = 60_000.0


def _bands_pay(pairs_skipped: float, n_features: int, n_blocks: int) -> bool:
    """Whether skipping ``pairs_skipped`` pairs saves more than ``n_blocks`` blocks cost."""
    return pairs_skipped * (_PAIR_NS[0] * n_features**2 + _PAIR_NS[1]) > n_blocks * _BLOCK_NS


#: The M-step sums by block only from this many variables on: below, the dense M-step's one
#: product over the packed monomials is cheaper than the blocks' many small ones.
_BAND_M_STEP_FROM = 17


@dataclass
class TimeBands:
    """Which (frame, Gaussian) pairs the time-local E- and M-step compute.

    Attributes
    ----------
    order : ndarray (K,)
        The Gaussians sorted by the time entry of their mean (stable).
    starts : ndarray (B,)
        First frame (row of the data) of each block of :data:`_BLOCK_FRAMES` rows.
    first, last : ndarray (B,)
        The block's Gaussians are ``order[first:last]`` (``last`` exclusive).
    resp_sorted : ndarray (N, K) or None
        The responsibilities with their columns in ``order`` (what the M-step sums by block).
    """

    order: np.ndarray
    starts: np.ndarray
    first: np.ndarray
    last: np.ndarray
    resp_sorted: np.ndarray | None = field(default=None, repr=False)

    def blocks(self, n_samples: int):
        """``(rows, first, last)`` of every block, ``rows`` a slice of the data's rows."""
        ends = np.append(self.starts[1:], n_samples)
        return [(slice(int(a), int(b)), int(f), int(e))
                for a, b, f, e in zip(self.starts, ends, self.first, self.last)]

    def area(self, n_samples: int) -> int:
        """(frame, Gaussian) pairs computed."""
        ends = np.append(self.starts[1:], n_samples)
        return int(np.sum((ends - self.starts) * (self.last - self.first)))


def _range_of(mask: np.ndarray):
    """First and one-past-last True of every row of a (B, K) mask whose rows each hold a True."""
    k = mask.shape[1]
    return mask.argmax(axis=1), k - mask[:, ::-1].argmax(axis=1)


def bound_variables(n_features: int) -> int:
    """How many leading variables the time-local bound of :func:`_block_bounds` uses: about a
    quarter of them, at most 12 (computing the bound costs ``(m/d)^2`` of the distances; on the
    PCA scores of the sweep, whose leading variables carry most of the variance, it leaves
    10-30% of the pairs at ``m = d/4``), and the time column alone (``m = 1``) below 9."""
    return int(min(12, max(1, round(n_features / 4))))


def _block_bounds(data: PackedData, means, covariances, upper, log_det, log_weights, order, starts, m,
                  time_column=0):
    """Upper bounds of the weighted log-density of every block's frames under every Gaussian
    (Gaussians sorted by ``order``), shape (B, K), from the marginal of ``m`` variables.

    The Mahalanobis distance is at least that of any leading block of the variables. Proof (a
    Schur complement): write ``Sigma = [[A, B^T], [B, C]]`` with ``A`` the leading ``m x m``
    block and ``x - mu = [a, r]``. The block factorisation ``Sigma = L diag(A, S) L^T`` with
    ``L = [[I, 0], [B A^-1, I]]`` and ``S = C - B A^-1 B^T`` (positive definite, as ``Sigma``
    is) gives ``(x - mu)^T Sigma^-1 (x - mu) = a^T A^-1 a + (r - B A^-1 a)^T S^-1 (r - B A^-1 a)
    >= a^T A^-1 a``. With ``Sigma^-1 = U U^T`` and ``U`` upper triangular, the leading
    ``m x m`` block of ``U`` is the same factor of ``A^-1``, so the bound is the sum of the first
    ``m`` of the ``d`` squares of the distance: ``log w_k + log N(x | mu_k, Sigma_k) <= log w_k
    - (d log 2 pi + log det Sigma_k + a^T A_k^-1 a) / 2``, computed per pair from ``m`` of the
    ``d`` variables and maximised over each block's frames. With ``m = 1`` it is the time
    column alone, ``(t - mu_t)^2 / Sigma_tt``, and over a block whose times lie in
    ``[t_lo, t_hi]``, ``(t - mu_t)^2`` is at least the squared distance of ``mu_t`` to that
    interval, which is what is computed then (no per-pair work).
    """
    if m == 1:
        t = data.X[:, time_column]
        lo, hi = np.minimum.reduceat(t, starts), np.maximum.reduceat(t, starts)
        mu = means[order, time_column]
        var = covariances[order, time_column, time_column]
        gap = np.maximum(np.maximum(lo[:, None] - mu, mu - hi[:, None]), 0.0)
        return (-0.5 * (data.n_features * _LOG_2PI + log_det) + log_weights)[order] - 0.5 * (gap * gap / var)
    lead = upper[order][:, :m, :m]
    pairs = _log_density_block(data.X[:, :m], _stacked(lead), _shifts(means[order][:, :m], lead),
                               log_det[order], data.n_features) + log_weights[order]
    return np.maximum.reduceat(pairs, starts, axis=0)


def _local_e_step(data: PackedData, weights, means, covariances, time_column=0):
    """The E-step computing only the (frame, Gaussian) pairs whose responsibility can be nonzero.

    Returns ``(log_norm (N,), resp (N, K), bands)`` with ``bands`` a :class:`TimeBands` for
    :func:`_local_m_step`, or ``None`` when the dense path (:func:`_e_step`) was taken because
    the bands would not pay (:func:`_bands_pay`: wide bands in early iterations or from a
    k-means start, small K, few variables).

    A pair is skipped when the bound of :func:`_block_bounds` puts its weighted log-density more
    than ``-_SKIP_BELOW`` = 746 + :data:`_SKIP_MARGIN` nats below the frame's largest one,
    computed exactly over a range of Gaussians that contains every pair not skipped: its
    shifted value is below -1002 exactly, so the dense path's exponential is 0.0 for it (it
    skips arguments below -746: :data:`_EXP_ZERO_BELOW`) unless rounding moved a log-density by
    more than 128 nats, i.e. a relative error above 10% (float64 rounding is ~1e-13 per
    operation). The frame's largest log-density is among the pairs computed (every skipped one is
    lower), so the row maximum, the exponentials, the sums (the rows are summed in the dense
    order, zeros where skipped) and the responsibilities are the dense path's arithmetic; only
    the matrix products run on sub-blocks, which BLAS may sum in another order.
    """
    n, d = data.n_samples, data.n_features
    k = len(weights)
    upper, log_det = precision_cholesky(covariances)
    log_weights = np.log(weights)
    starts = np.arange(0, n, _BLOCK_FRAMES)
    if not _bands_pay(n * k, d, len(starts)):  # not even if every pair were skipped
        return (*_dense_e_step(data, log_weights, means, upper, log_det), None)
    order = np.argsort(means[:, time_column], kind="stable")
    m = bound_variables(d) if time_column == 0 else 1  # the leading variables must hold time
    bound = _block_bounds(data, means, covariances, upper, log_det, log_weights, order, starts, m, time_column)
    first, last = _range_of(bound >= bound.max(axis=1, keepdims=True) + (_SKIP_BELOW - _BAND_GUESS))
    bands = TimeBands(order, starts, first, last)
    if not _bands_pay(n * k - bands.area(n), d, len(starts)):
        return (*_dense_e_step(data, log_weights, means, upper, log_det), None)
    stacked, shift = _stacked(upper[order]), _shifts(means[order], upper[order])
    log_det_s, log_weights_s = log_det[order], log_weights[order]

    def weighted(rows, a, b):
        dens = _log_density_block(data.X[rows], stacked[:, a * d:b * d], shift[a * d:b * d], log_det_s[a:b], d)
        return dens + log_weights_s[a:b]

    p_sorted = np.zeros((n, k))
    top = np.empty(n)
    for j, (rows, a, b) in enumerate(bands.blocks(n)):
        block = weighted(rows, a, b)
        block_top = block.max(axis=1)
        need_a, need_b = _range_of(bound[j:j + 1] >= block_top.min() + _SKIP_BELOW)
        need_a, need_b = int(need_a[0]), int(need_b[0])
        if need_a < a or need_b > b:  # widen the range: more Gaussians only raise the maxima
            parts = ([weighted(rows, need_a, a)] if need_a < a else []) + [block] + \
                    ([weighted(rows, b, need_b)] if need_b > b else [])
            block = np.concatenate(parts, axis=1)
            a, b = min(a, need_a), max(b, need_b)
            first[j], last[j] = a, b
            block_top = block.max(axis=1)
        shifted = block - block_top[:, None]
        np.exp(shifted, out=p_sorted[rows, a:b], where=shifted >= _EXP_ZERO_BELOW)
        top[rows] = block_top
    inverse = np.argsort(order)
    resp = p_sorted[:, inverse]
    total = resp.sum(axis=1, keepdims=True)  # the dense order of every row's terms
    resp /= total
    p_sorted /= total
    log_norm = np.log(total[:, 0]) + top
    bands.resp_sorted = p_sorted
    return log_norm, resp, bands


def _dense_e_step(data, log_weights, means, upper, log_det):
    """:func:`_e_step` from the Cholesky factors: ``(log_norm (N,), resp (N, K))``."""
    dens = _log_density_block(data.X, _stacked(upper), _shifts(means, upper), log_det, data.n_features)
    log_norm, _, p = _normalise(dens + log_weights)
    return log_norm, p


def _local_m_step(data: PackedData, resp, reg_covar, bands: TimeBands | None):
    """:func:`m_step` summing over each block's range of Gaussians only (the responsibilities
    outside it are exactly 0.0, see :func:`_local_e_step`); :func:`m_step` when ``bands`` is None.

    The second moments of a block are ``sum_n r_nk x_n x_n^T`` from the block's rows of ``X``
    (one batched product per block, ``(r x)^T x``), not from the packed monomials: a narrow
    band would still read every frame's ``d(d+1)/2`` monomials, which at large D' costs more
    memory traffic than the products cost arithmetic.
    """
    if bands is None or data.n_features < _BAND_M_STEP_FROM:
        return m_step(data, resp, reg_covar)
    k, d = resp.shape[1], data.n_features
    mass = resp.sum(axis=0) + _MASS_FLOOR
    sum_x = np.zeros((k, d))
    second = np.zeros((k, d, d))
    p_sorted = bands.resp_sorted
    for rows, a, b in bands.blocks(data.n_samples):
        r = p_sorted[rows, a:b].T  # (Gaussians, frames)
        x = data.X[rows]
        sum_x[a:b] += r @ x
        second[a:b] += np.swapaxes(r[:, :, None] * x, 1, 2) @ x
    inverse = np.argsort(bands.order)
    return _parameters(data, mass, sum_x[inverse], second[inverse][:, data.rows, data.cols], reg_covar)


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
                       random_state=None, time_local=False):
    """Initial weights, means (centred coordinates) and covariances (see the module docstring).

    With ``time_local`` and frames in time order, the equal-time-bin start is summed bin by bin
    (:func:`_local_m_step`: every frame has one nonzero responsibility, its bin's).
    """
    if init == "time":
        t = data.X[:, time_column]
        resp = time_based_responsibilities(t, n_components)
        if time_local and data.n_features >= _BAND_M_STEP_FROM and np.all(np.diff(t) >= 0):
            label = resp.argmax(axis=1)
            starts = np.arange(0, data.n_samples, _BLOCK_FRAMES)
            ends = np.append(starts[1:], data.n_samples) - 1
            bands = TimeBands(np.arange(n_components), starts, label[starts], label[ends] + 1, resp)
            return _local_m_step(data, resp, reg_covar, bands)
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
    (covariances, their factors and inverses). This is the dense path's peak; the time-local
    path (the default) holds two ``N x K`` arrays and per-block products instead, less than this,
    so the estimate bounds both. Checked against measured peaks by benchmarks/bench_memory.py and
    tests/test_memory_bounds.py.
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
    time_local: bool = True,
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
        Column of ``X`` holding time (for ``init="time"`` and the time-local E- and M-steps).
    time_local : bool
        Compute only the (frame, Gaussian) pairs whose responsibility can be nonzero
        (:func:`_local_e_step`, :func:`_local_m_step`); the dense path where the bands are wide.
        ``False`` is the dense reference: every pair at every iteration.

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
    if time_local:
        def e_step_of(*params):
            return _local_e_step(*params, time_column=time_column)
    else:
        def e_step_of(*params):
            log_norm, _, resp = _e_step(*params)
            return log_norm, resp, None
    best = None
    for _ in range(max(1, int(n_init))):
        weights, means, covs = initial_parameters(
            data, n_components, init=init, reg_covar=reg_covar, time_column=time_column, random_state=rng,
            time_local=time_local,
        )
        lower_bound, converged, n_iter = -np.inf, False, 0
        for n_iter in range(1, max_iter + 1):
            previous = lower_bound
            log_norm, resp, bands = e_step_of(data, weights, means, covs)
            lower_bound = float(log_norm.mean())
            weights, means, covs = _local_m_step(data, resp, reg_covar, bands)
            if abs(lower_bound - previous) < tol:
                converged = True
                break
        if best is None or lower_bound > best[0]:
            best = (lower_bound, weights, means, covs, n_iter, converged)
    _, weights, means, covs, n_iter, converged = best
    log_norm, resp, _ = e_step_of(data, weights, means, covs)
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
