"""Least-squares fit of an object's recent positions to a constant acceleration plus one sinusoid.

A weave.

A constant-acceleration Kalman filter cannot follow the acceleration of a fast weave (3-5 Hz, 1-2
cm: 20 m/s^2 and 600 m/s^3 peaks) without letting through the tracker's noise: its white-jerk model
lags or is noisy, 3-5 m/s^2 rms either way. A model that contains the weave needs neither. Over the
last ``window`` s of samples, each axis is fitted to

    p(tau) = c0 + c1 u + c2 u^2 + alpha sin(omega tau) + beta cos(omega tau),   u = tau / window,

with tau = t - t_newest (s, <= 0) and one angular frequency omega (rad/s) shared by the three axes.
For a given omega the five coefficients per axis are linear least squares (the same design matrix
for every axis, so ordinary least squares is also the generalized one for a constant 3x3 noise
covariance); omega minimises the residual over a grid, refined by parabolic steps and tracked from
one fit to the next. Below ``min_cycles`` periods in the window a sinusoid cannot be told from the
polynomial, so the polynomial alone (constant acceleration) is fitted.

The fit is *consistent* when its residuals match the samples' covariances: the mean normalized
residual (chi-square of the residuals over its degrees of freedom, 1 expected) is at most
``max_chi2_ratio``. A release, a catch or a knock inside the window breaks that, as does a motion
neither model describes.

Units: m, s, rad/s. Frame: the samples' (the base frame). No rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import weave_kernels as wk


@dataclass(frozen=True)
class WeaveFitConfig:
    window: float = 0.3  # s of samples fitted
    min_samples: int = 150  # fewer valid samples in the window: no fit
    min_cycles: float = 0.5  # periods of the sinusoid in the window, at least
    max_frequency: float = 15.0  # Hz, highest sinusoid searched (physiological tremor is 8-12 Hz)
    grid_points: int = 30  # frequencies of the full search, log-spaced
    full_search_every: int = 50  # fits between full searches of the grid
    refine_every: int = 5  # fits between parabolic refinements of omega (between them it is held)
    min_sinusoid_gain: float = (
        30.0  # drop of the residual (in units of the samples' variance; 6 more
    )
    #                                     coefficients and omega) for the sinusoid to be kept
    max_chi2_ratio: float = 1.25  # consistency limit of the mean normalized residual (1 expected)
    recent_samples: int = 20  # ... and over the newest samples alone, where a change shows first
    max_recent_chi2_ratio: float = (
        2.5  # (about the 99.9 % point of the mean of 20 chi-square(3) samples / 3)
    )
    refit_interval: float = (
        0.008  # s: a fit stands until a sample this much newer arrives (WeaveEstimate.at
    )
    #                                     carries it forward meanwhile)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.window) and self.window > 0):
            raise ValueError(f"window must be a positive number of seconds, got {self.window!r}")
        if self.min_samples < 16:
            raise ValueError(f"min_samples must be at least 16, got {self.min_samples!r}")
        if not (self.min_cycles > 0 and self.max_frequency > self.min_cycles / self.window):
            raise ValueError("max_frequency must exceed min_cycles / window")


@dataclass(frozen=True)
class WeaveEstimate:
    """The fitted motion at the newest fitted sample's time ``time`` (s), and the fitted model."""

    time: float
    position: np.ndarray  # m
    velocity: np.ndarray  # m/s
    acceleration: np.ndarray  # m/s^2
    frequency: float  # Hz of the sinusoid (0: the constant-acceleration model alone)
    chi2_ratio: float  # mean normalized residual (1 expected when the model fits)
    recent_chi2_ratio: float  # the same over the newest ``recent_samples``
    consistent: bool
    sinusoid: np.ndarray  # (2, 3): alpha, beta per axis, m (zeros without a sinusoid)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of the fitted model at t.

        For the few ms between the fit and a control cycle: the polynomial part's acceleration is
        constant, the sinusoid goes on turning.
        """
        dt = t - self.time
        w = 2.0 * math.pi * self.frequency
        alpha, beta = self.sinusoid
        # the polynomial part: the state at `time` less the sinusoid's share there, carried at
        # constant acceleration; plus the sinusoid evaluated at dt
        a_poly = self.acceleration + w * w * beta
        v_poly = self.velocity - w * alpha
        p_poly = self.position - beta
        s, c = math.sin(w * dt), math.cos(w * dt)
        return (
            p_poly + v_poly * dt + 0.5 * a_poly * dt * dt + alpha * s + beta * c,
            v_poly + a_poly * dt + w * (alpha * c - beta * s),
            a_poly - w * w * (alpha * s + beta * c),
        )


class WeaveFit:
    """Sliding window of stamped samples and the fit over it.

    Feed every accepted sample with :meth:`add`; :meth:`estimate` returns the fit (refitted every
    ``refit_interval``; :meth:`WeaveEstimate.at` carries it forward in between), or None when the
    window holds too few samples. About 0.1 ms per fit of 300 samples.
    """

    def __init__(self, config: WeaveFitConfig | None = None) -> None:
        self.config = c = config or WeaveFitConfig()
        self._capacity = 1024
        self._t = np.empty(self._capacity)
        self._z = np.empty((self._capacity, 3))
        self._w = np.empty((self._capacity, 3, 3))  # inverse covariances
        self._var = np.empty(self._capacity)  # mean variance of the three axes, m^2
        self._first = self._end = 0  # the window is [_first, _end)
        self._omega = 0.0
        self._fits_since_search = c.full_search_every
        self.grid_searches = 0  # full frequency searches so far (cost: ~30 fits each)
        self._cached: WeaveEstimate | None = None
        self._omega_min = 2.0 * math.pi * c.min_cycles / c.window
        self._grid = np.geomspace(self._omega_min, 2.0 * math.pi * c.max_frequency, c.grid_points)

    def clear(self) -> None:
        """Forget the samples (the object was restarted: the window must not span the change)."""
        self._first = self._end = 0
        self._omega = 0.0
        self._fits_since_search = self.config.full_search_every
        self._cached = None

    def add(self, t: float, z, covariance, inverse=None) -> None:
        """Add one accepted sample.

        One accepted sample: stamp t (s), position z (m), its 3x3 covariance (m^2) and, if the
        caller has it, the covariance's inverse.
        """
        if self._end == self._capacity:
            live = self._end - self._first
            if live * 2 > self._capacity:  # more samples per window than room: grow
                self._capacity *= 2
                self._t, self._z, self._w, self._var = (
                    np.resize(a, (self._capacity,) + a.shape[1:])
                    for a in (self._t, self._z, self._w, self._var)
                )
            for a in (self._t, self._z, self._w, self._var):
                a[:live] = a[self._first:self._end]
            self._first, self._end = 0, live
        i = self._end
        covariance = np.asarray(covariance, dtype=float)
        self._t[i], self._z[i], self._w[i] = (
            t,
            z,
            np.linalg.inv(covariance) if inverse is None else inverse,
        )
        self._var[i] = (covariance[0, 0] + covariance[1, 1] + covariance[2, 2]) / 3.0
        self._end += 1
        oldest = t - self.config.window
        while self._t[self._first] < oldest:
            self._first += 1

    def estimate(self) -> WeaveEstimate | None:
        """Return the fit over the window.

        Refitted once the newest sample is ``refit_interval`` newer than the last fit, or after
        :meth:`clear`.
        """
        n = self._end - self._first
        if self._cached is not None and (
            n == 0 or self._t[self._end - 1] - self._cached.time < self.config.refit_interval
        ):
            return self._cached
        if n < self.config.min_samples:
            return None
        window = self.config.window
        t, Z = self._t[self._first:self._end], self._z[self._first:self._end]
        tau = t - t[-1]
        u = tau / window
        problem = _Problem(u, tau, Z)
        coef, ss, omega = *problem.polynomial(), 0.0
        sine_omega, sine_coef, sine_ss = self._best_sinusoid(problem)
        self._omega = (
            sine_omega  # tracked whether or not the sinusoid is kept: the grid is searched
        )
        #                                 only every full_search_every fits either way
        variance = float(np.mean(self._var[self._first:self._end]))
        if (ss - sine_ss) / variance >= self.config.min_sinusoid_gain:
            omega, coef = sine_omega, sine_coef
        chi2, recent = wk.chi2(
            tau,
            u,
            Z,
            self._w[self._first:self._end],
            coef,
            coef.shape[0],
            omega,
            self.config.recent_samples,
        )
        dof = 3 * n - (3 * coef.shape[0] + (1 if omega else 0))
        ratio = chi2 / dof
        recent_ratio = recent / (3 * min(n, self.config.recent_samples))
        alpha, beta = sinusoid = coef[3:5].copy() if omega else np.zeros((2, 3))
        position = coef[0] + beta
        velocity = coef[1] / window + omega * alpha
        acceleration = 2.0 * coef[2] / window**2 - omega * omega * beta
        self._cached = WeaveEstimate(
            float(t[-1]),
            position,
            velocity,
            acceleration,
            omega / (2.0 * math.pi),
            float(ratio),
            float(recent_ratio),
            bool(
                ratio <= self.config.max_chi2_ratio
                and recent_ratio <= self.config.max_recent_chi2_ratio
            ),
            sinusoid,
        )
        return self._cached

    def _best_sinusoid(self, problem: "_Problem") -> tuple[float, np.ndarray, float]:
        """Return the sinusoid with the least residual, and its coefficients.

        (omega, coefficients (5, 3), residual sum of squares) of the sinusoid with the least
        residual: a full search over the grid every ``full_search_every`` fits, a parabolic
        refinement of the last omega every ``refine_every``, else the last omega.
        """
        c = self.config
        self._fits_since_search += 1
        if self._omega <= 0.0 or self._fits_since_search >= c.full_search_every:
            self._fits_since_search = 0
            self.grid_searches += 1
            fits = [(problem.sinusoid(w), float(w)) for w in self._grid]
            i = min(range(len(fits)), key=lambda k: fits[k][0][1])
            step = 0.5 * float(
                self._grid[min(i + 1, len(self._grid) - 1)] - self._grid[max(i - 1, 0)]
            )
        elif self._fits_since_search % c.refine_every == 0:
            fits, i, step = [(problem.sinusoid(self._omega), self._omega)], 0, 0.02 * self._omega
        else:
            (coef, ss), omega = problem.sinusoid(self._omega), self._omega
            return omega, coef, ss
        (coef, ss), omega = fits[i]
        best = (ss, omega, coef)
        lo, hi = max(omega - step, self._omega_min), omega + step
        (c_lo, r_lo), (c_hi, r_hi) = problem.sinusoid(lo), problem.sinusoid(hi)
        best = min(best, (r_lo, lo, c_lo), (r_hi, hi, c_hi), key=lambda f: f[0])
        curvature = r_lo - 2.0 * ss + r_hi
        if curvature > 0.0:  # parabolic step to the residual's minimum in omega
            shift = float(np.clip(0.5 * (r_lo - r_hi) / curvature, -1.0, 1.0)) * step
            candidate = max(omega + shift, self._omega_min)
            c_new, r_new = problem.sinusoid(candidate)
            best = min(best, (r_new, candidate, c_new), key=lambda f: f[0])
        return best[1], best[2], best[0]


class _Problem:
    """Least squares of one window (compiled, :mod:`.weave_kernels`).

    The polynomial's normal equations once, the sinusoid's columns per omega. The residual sum of
    squares (unweighted: the ordinary least squares objective) comes from the normal equations,
    without forming the residuals.
    """

    def __init__(self, u: np.ndarray, tau: np.ndarray, Z: np.ndarray) -> None:
        self.u, self.tau, self.Z = u, tau, Z
        self.G, self.b, self._coef = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        self._ss, self.zz = wk.polynomial(u, Z, self.G, self.b, self._coef)

    def polynomial(self) -> tuple[np.ndarray, float]:
        return self._coef, self._ss

    def sinusoid(self, omega: float) -> tuple[np.ndarray, float]:
        coef = np.empty((5, 3))
        ss = wk.sinusoid(self.tau, self.u, self.Z, self.G, self.b, self.zz, float(omega), coef)
        return coef, ss
