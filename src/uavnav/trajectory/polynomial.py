"""Piecewise polynomials in local segment time: the form every solved trajectory takes.

Segment ``i`` covers global time ``[b_i, b_i + T_i]`` with breakpoints ``b = [0, T_0, T_0 + T_1,
…]``. Inside it the value is ``p_i(τ) = Σ_j c[i, j] τ^j`` with the local time ``τ = t − b_i`` in
seconds and the coefficients in **ascending** powers of ``τ`` (``c[i, 0]`` is the value at the
segment's start). That is the layout Crazyswarm uploads, so exports copy coefficients unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.trajectory.inputs import check_positive_durations


def falling_factorials(degree: int, k: int) -> np.ndarray:
    """``j!/(j−k)!`` for ``j = 0..degree`` (zero where ``j < k``): the k-th derivative's factors."""
    j = np.arange(degree + 1)
    out = np.zeros(degree + 1)
    for idx in range(k, degree + 1):
        out[idx] = math.perm(int(j[idx]), k)
    return out


def unit_cost_matrix(degree: int, r: int) -> np.ndarray:
    """Q with ``∫₀¹ (q^(r)(s))² ds = aᵀ Q a`` for ``q(s) = Σ a_j s^j`` (exact rationals)."""
    f = falling_factorials(degree, r)
    j = np.arange(degree + 1)
    power = j[:, None] + j[None, :] - 2 * r + 1
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(power > 0, np.outer(f, f) / np.where(power > 0, power, 1), 0.0)
    return q


@dataclass(frozen=True, eq=False)
class PiecewisePolynomial:
    """An immutable piecewise polynomial p: [0, duration] → R^dim.

    Evaluation is clamped: before 0 and after ``duration`` the position holds its end value and
    every derivative is zero, which is what a vehicle holding its final hover should follow.
    """

    coefficients: np.ndarray
    """(S, D+1, dim): segment, ascending power of local time τ (s), axis."""
    durations: np.ndarray
    """(S,) seconds, all positive."""

    def __post_init__(self) -> None:
        coeffs = np.array(self.coefficients, dtype=float)
        durations = np.array(self.durations, dtype=float).reshape(-1)
        if coeffs.ndim != 3:
            raise TrajectoryError(
                f"coefficients must be (segments, degree+1, dim), got shape {coeffs.shape}"
            )
        if coeffs.shape[0] != durations.shape[0] or coeffs.shape[0] < 1:
            raise TrajectoryError(
                f"durations has {durations.shape[0]} entries but coefficients has "
                f"{coeffs.shape[0]} segments; need one duration per segment (at least one)"
            )
        check_positive_durations(durations)
        if not np.all(np.isfinite(coeffs)):
            seg = int(np.argwhere(~np.isfinite(coeffs))[0, 0])
            raise TrajectoryError(f"coefficients of segment {seg} are not finite")
        coeffs.setflags(write=False)
        durations.setflags(write=False)
        object.__setattr__(self, "coefficients", coeffs)
        object.__setattr__(self, "durations", durations)
        breaks = np.concatenate(([0.0], np.cumsum(durations)))
        breaks.setflags(write=False)
        object.__setattr__(self, "_breakpoints", breaks)

    # -- shape ----------------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        return int(self.coefficients.shape[0])

    @property
    def degree(self) -> int:
        return int(self.coefficients.shape[1] - 1)

    @property
    def dim(self) -> int:
        return int(self.coefficients.shape[2])

    @property
    def breakpoints(self) -> np.ndarray:
        """(S+1,) global times of the segment boundaries, from 0 to ``duration``."""
        return self._breakpoints  # type: ignore[attr-defined]

    @property
    def duration(self) -> float:
        return float(self.breakpoints[-1])

    # -- evaluation -----------------------------------------------------------------------------
    def evaluate(self, t: float | np.ndarray, derivative: int = 0) -> np.ndarray:
        """Value or k-th time derivative at time(s) ``t``, shape ``t.shape + (dim,)``."""
        if not (isinstance(derivative, (int, np.integer)) and derivative >= 0):
            raise TrajectoryError(f"derivative must be a non-negative integer, got {derivative!r}")
        k = int(derivative)
        t_arr = np.asarray(t, dtype=float)
        flat_t = t_arr.reshape(-1)
        if not np.all(np.isfinite(flat_t)):
            raise TrajectoryError("evaluation times must be finite")
        out_shape = (*t_arr.shape, self.dim)
        if k > self.degree:
            return np.zeros(out_shape)
        duration = self.duration
        clamped = np.clip(flat_t, 0.0, duration)
        seg = np.clip(
            np.searchsorted(self.breakpoints, clamped, side="right") - 1, 0, self.n_segments - 1
        )
        tau = clamped - self.breakpoints[seg]
        factors = falling_factorials(self.degree, k)[k:]  # (D+1-k,)
        coeffs = self.coefficients[seg, k:, :] * factors[None, :, None]  # (n, D+1-k, dim)
        # Horner's rule over the remaining powers.
        value = coeffs[:, -1, :].copy()
        for j in range(coeffs.shape[1] - 2, -1, -1):
            value = value * tau[:, None] + coeffs[:, j, :]
        if k > 0:
            value[(flat_t < 0.0) | (flat_t > duration)] = 0.0
        return value.reshape(out_shape)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return self.evaluate(t)

    def knot_values(self, derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """k-th derivative at each segment's start and end (τ = 0 and τ = T_i), (S, dim) each.

        Comparing ``end[i]`` with ``start[i+1]`` measures continuity at interior breakpoints
        without the ambiguity of evaluating exactly at a breakpoint.
        """
        k = int(derivative)
        if k > self.degree:
            zeros = np.zeros((self.n_segments, self.dim))
            return zeros, zeros
        factors = falling_factorials(self.degree, k)
        start = self.coefficients[:, k, :] * factors[k]
        powers = self.durations[:, None] ** np.maximum(np.arange(self.degree + 1) - k, 0)
        weights = factors[None, :] * powers  # factors vanish below power k
        end = np.einsum("sj,sjd->sd", weights, self.coefficients)
        return start, end

    # -- cost -----------------------------------------------------------------------------------
    def cost(self, r: int) -> float:
        """∫₀^duration ‖dʳp/dtʳ‖² dt, exact (closed form per segment, summed over axes)."""
        if not (isinstance(r, (int, np.integer)) and r >= 0):
            raise TrajectoryError(f"cost order r must be a non-negative integer, got {r!r}")
        if r > self.degree:
            return 0.0
        # In normalised time s = τ/T: a_j = c_j T^j and ∫₀^T (p^(r))² dτ = T^(1−2r) aᵀ Q a.
        powers = self.durations[:, None] ** np.arange(self.degree + 1)[None, :]
        a = self.coefficients * powers[:, :, None]
        q = unit_cost_matrix(self.degree, int(r))
        per_segment = np.einsum("sid,ij,sjd->s", a, q, a)
        return float(np.sum(per_segment * self.durations ** (1.0 - 2.0 * r)))

    def snap_cost(self) -> float:
        """∫‖snap‖² dt, the objective of minimum-snap trajectories (m²/s⁷)."""
        return self.cost(4)

    # -- transforms -----------------------------------------------------------------------------
    def time_scaled(self, factor: float) -> PiecewisePolynomial:
        """The same path flown ``factor`` times slower: durations × factor, t ↦ t / factor."""
        factor = float(factor)
        if not (math.isfinite(factor) and factor > 0):
            raise TrajectoryError(f"time scale factor must be positive and finite, got {factor}")
        scale = factor ** -np.arange(self.degree + 1, dtype=float)
        return PiecewisePolynomial(
            self.coefficients * scale[None, :, None], self.durations * factor
        )

    def with_degree(self, degree: int) -> PiecewisePolynomial:
        """Zero-padded to a higher degree (same function), e.g. a cubic stored as 8 coefficients."""
        if degree < self.degree:
            raise TrajectoryError(
                f"cannot lower the degree from {self.degree} to {degree} without changing the curve"
            )
        pad = np.zeros((self.n_segments, degree - self.degree, self.dim))
        return PiecewisePolynomial(np.concatenate([self.coefficients, pad], axis=1), self.durations)
