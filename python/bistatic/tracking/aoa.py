# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Angle of arrival from the surveillance-array snapshots, and triangulation.

A uniform linear array only sees cos(angle from its axis): the estimate is an
angle theta in [0, 180] deg from the axis, and the bearing (absolute angle,
from the x axis, counter-clockwise) is axis + theta or axis - theta: the
mirror ambiguity. :func:`candidate_bearings_deg` gives both; the tracker picks
a side per receiver (see start.resolve_mirror).

Estimators (geometry.steering_vector is the array model):
* ``beamscan``: maximise |a(theta)^H x|^2 over theta. With one snapshot per hop
  and one target this is the maximum-likelihood estimate.
* ``music``: covariance of the snapshots given (one or several hops),
  forward-backward averaged, one-source noise subspace; pseudo-spectrum
  1 / |E_n^H a|^2. With a single snapshot it peaks where beamscan does.
Both search a 0.5 deg grid, then a 0.01 deg grid around the peak and a parabola.
"""

import math
from collections import deque

import numpy as np
import pmt
from gnuradio import gr

from .. import geometry, grlog
from ..blas import single_threaded_blas
from . import gapfill

FINE_STEP_DEG = 0.01  # refinement grid around the coarse peak


class AoaEstimator:
    """Angle from the array axis, deg in [0, 180], of a ULA snapshot (M complex values)."""

    def __init__(self, num_elements, spacing_m, axis_deg, carrier_hz, method="beamscan",
                 grid_step_deg=0.5, log=None):
        """log: the grlog.BlockLog of the block using this estimator (a named one if None)."""
        if int(num_elements) < 2:
            raise ValueError(f"num_elements must be >= 2 for an angle, got {num_elements}")
        if not (math.isfinite(spacing_m) and spacing_m > 0):
            raise ValueError(f"spacing_m must be positive, got {spacing_m}")
        if not math.isfinite(axis_deg):
            raise ValueError(f"axis_deg must be finite, got {axis_deg}")
        if method not in ("beamscan", "music"):
            raise ValueError(f"method must be 'beamscan' or 'music', got {method!r}")
        if not (grid_step_deg > 0 and grid_step_deg <= 10):
            raise ValueError(f"grid_step_deg must be in (0, 10], got {grid_step_deg}")
        single_threaded_blas()  # M x M covariances per window (blas.py)
        self.num_elements = int(num_elements)
        # set by a PhaseErrorMonitor of this array (its echo's element phases)
        self.phase_error_monitor = None
        self.spacing_m = float(spacing_m)
        self.axis_deg = float(axis_deg)
        self.wavelength = geometry.wavelength_m(carrier_hz)
        if self.spacing_m > self.wavelength / 2 * 1.05:
            (log or grlog.BlockLog("aoa_estimator")).warning(
                "array spacing %.4f m > lambda/2 = %.4f m: grating lobes possible",
                self.spacing_m, self.wavelength / 2)
        self.method = method
        self.grid = np.arange(0.0, 180.0 + 1e-9, grid_step_deg)
        self._step_deg = float(self.grid[1] - self.grid[0])
        # conj(a(theta)) rows, steered once here, not per call: estimate() runs for every
        # detection of every hop; the refinement grid too
        self._ac_grid = self._steer(self.grid).conj()
        self._fine = np.arange(0.0, 180.0 + 1e-9, FINE_STEP_DEG)
        self._ac_fine = self._steer(self._fine).conj()
        self._memo = {}  # snapshot bytes -> angle: the tracker asks again for the same ones

    def _steer(self, theta_deg):
        """(len(theta), M) steering vectors of the array."""
        return geometry.steering_vector(np.atleast_1d(np.asarray(theta_deg, float)),
                                        self.num_elements, self.spacing_m, self.wavelength)

    def _spectrum_fn(self, x):
        """The pseudo-spectrum over rows Ac = conj(a(theta)) of snapshots x (N x M)."""
        if self.method == "beamscan":
            if len(x) == 1:  # the tracker's case: one hop's snapshot
                x0 = x[0]
                return lambda Ac: np.abs(Ac @ x0) ** 2
            # mean over snapshots of |a^H x|^2, one matrix product
            return lambda Ac: np.mean(np.abs(x @ Ac.T) ** 2, axis=0)
        R = x.T @ x.conj() / len(x)
        J = np.eye(self.num_elements)[::-1]
        R = 0.5 * (R + J @ R.conj() @ J)          # forward-backward
        w, V = np.linalg.eigh(R)
        En = V[:, :-1]                               # all but the strongest: noise
        return lambda Ac: 1.0 / np.maximum(np.sum(np.abs(Ac @ En) ** 2, axis=1), 1e-12)

    def estimate(self, snapshots):
        """Angle from the axis (deg, [0, 180]) or NaN for a useless snapshot."""
        x = np.asarray(snapshots, complex)
        key = x.tobytes()
        th = self._memo.get(key)
        if th is None:
            if len(self._memo) >= 256:
                self._memo.clear()
            th = self._memo[key] = self._estimate(x)
        return th

    def _estimate(self, x):
        if x.size == 0 or x.size % self.num_elements:
            return math.nan
        mag = np.abs(x)
        if not (np.isfinite(mag).all() and mag.any()):
            return math.nan
        spec = self._spectrum_fn(x.reshape(-1, self.num_elements))
        i = int(np.argmax(spec(self._ac_grid)))
        # refine: the fine grid one coarse step either side of the peak, then a parabola
        peak, step = float(self.grid[i]), self._step_deg
        lo = max(0, int(round((peak - step) / FINE_STEP_DEG)))
        hi = min(len(self._fine) - 1, int(round((peak + step) / FINE_STEP_DEG)))
        s = spec(self._ac_fine[lo:hi + 1])
        j = int(np.argmax(s))
        th = float(self._fine[lo + j])
        if 0 < j < len(s) - 1:
            den = s[j - 1] - 2 * s[j] + s[j + 1]
            if den < 0:
                th += 0.5 * float(s[j - 1] - s[j + 1]) / float(den) * FINE_STEP_DEG
        return min(max(th, 0.0), 180.0)


class PhaseErrorMonitor:
    """How far an array's element phases are from a plane wave, measured on the echo itself,
    and the bearing bias that implies.

    Element phase errors phi_m split into a mean, a slope across the elements and the rest.
    The slope shifts the spatial frequency psi = k d cos(theta): a bearing bias the echo
    cannot tell from the angle. The rest (M - 2 degrees of freedom) does not fit any plane
    wave: the snapshot's phases, relative to the steering vector of the estimated angle, keep
    it. For phase errors independent across elements with rms sigma the rest has
    E[sum r_m^2] = (M - 2) sigma^2 and the slope's standard deviation is
    sigma / sqrt(sum (m - mean)^2); the bias sigma is that over k d sin(theta). The pattern of
    a fixed array is the same on every hop: the per-element median of the newest
    window_hops residuals (a clutter hop's does not count) is the measurement. Needs M >= 3.
    """

    def __init__(self, estimator, window_hops=200, min_hops=20):
        self.estimator = estimator
        M = estimator.num_elements
        self._m = np.arange(M) - (M - 1) / 2.0
        self._A = np.stack([np.ones(M), self._m], axis=1)
        self._pinv = np.linalg.pinv(self._A)
        self._res = deque(maxlen=int(window_hops))
        self.min_hops = int(min_hops)
        # the array's own record of what its echo says of its element phases: the fusion
        # EKF's bias prior of an uncalibrated array (fusion.FusionEKF) reads it there
        estimator.phase_error_monitor = self

    def push(self, snapshot, theta_deg):
        """One hop's snapshot of the echo and its estimated angle from the axis (deg)."""
        e = self.estimator
        x = np.asarray(snapshot, complex)
        if e.num_elements < 3 or x.shape != (e.num_elements,) or not math.isfinite(theta_deg):
            return
        y = x * np.conj(e._steer(theta_deg)[0])
        if not np.all(np.abs(y) > 0):
            return
        ph = np.unwrap(np.angle(y * np.conj(y[0])))
        self._res.append(ph - self._A @ (self._pinv @ ph))

    def phase_sigma_deg(self):
        """The rms element phase error (deg) that does not fit a plane wave, or NaN."""
        M = self.estimator.num_elements
        if M < 3 or len(self._res) < self.min_hops:
            return math.nan
        r = np.median(np.array(self._res), axis=0)
        return math.degrees(math.sqrt(float(np.sum(r ** 2)) / (M - 2)))

    def bias_sigma_deg(self, theta_deg=90.0):
        """The standard deviation (deg) of the bearing bias that such phase errors give at
        theta_deg from the axis (sin clipped at 0.25 as the EKF's endfire growth), or NaN."""
        s = self.phase_sigma_deg()
        if not math.isfinite(s):
            return math.nan
        e = self.estimator
        kd = 2 * math.pi * e.spacing_m / e.wavelength
        slope = math.radians(s) / math.sqrt(float(np.sum(self._m ** 2)))
        return math.degrees(slope / (kd * max(math.sin(math.radians(theta_deg)), 0.25)))


class BearingNoiseMonitor:
    """The noise of each hop's bearing, measured on the snapshot itself.

    A snapshot is x = s g * a(theta) + n: g the array's element pattern (gain and phase
    errors, what a calibration leaves; fixed over the window), n independent per element,
    E|n_m|^2 = sigma_n^2. Each hop's y = x / (s_hat a(theta_hat)) samples g; the window's
    per-element median is the pattern, and what a hop's snapshot leaves of it (s refitted),
    |x - s' g a|^2, is sigma_n^2 / 2 times a chi-square of 2M - 3 degrees of freedom (2M real
    values, less the angle, |s| and arg s). The per-hop phase noise of an element is
    sigma_n^2 / (2 |s|^2); its least-squares slope across the elements, the spatial
    frequency psi = k d cos(theta), has the variance of that over sum (m - mean)^2 (the
    Cramer-Rao bound of one snapshot); sigma_theta = sigma_psi / (k d sin(theta)).
    :meth:`sigma_deg` gives it at broadside (the EKF grows it as 1/sin(theta) itself).

    It follows the world's noise, not an assumed one: on recordings with thermal noise
    independent per element at 30 dB it is 0.1-0.3 deg, on the module's own simulator's
    0.01-0.05 deg, and the bearings' measured scatter agrees within 20 % in both
    (tests/bench/bearing_errors.py prints the two side by side). A measuring instrument, not
    the EKF's bearing sigma: as that (the tracker's former aoa_error_model "noise") it lost on
    both worlds' arrays, whose tracks are limited by the bearings' bias, not their noise
    (docs/results.md)."""

    def __init__(self, estimator, window_hops=200, min_hops=10):
        self.estimator = estimator
        M = estimator.num_elements
        m = np.arange(M) - (M - 1) / 2.0
        self._sum_m2 = float(np.sum(m ** 2))
        self._kd = 2 * math.pi * estimator.spacing_m / estimator.wavelength
        self._dof = 2 * M - 3
        # median of a chi-square of dof degrees of freedom over dof (Wilson-Hilferty)
        self._median_chi2 = self._dof * (1 - 2 / (9 * self._dof)) ** 3
        self._y = deque(maxlen=int(window_hops))   # per hop x / (s a): the pattern's sample
        self._s2 = deque(maxlen=int(window_hops))  # per hop |s|^2
        self.min_hops = int(min_hops)
        self._noise = None   # (hops seen, sigma_n^2) cached

    @staticmethod
    def _fit(x, a):
        s = complex(np.vdot(a, x)) / float(np.vdot(a, a).real)
        return s

    def push(self, snapshot, theta_deg):
        """One hop's snapshot of the echo and its estimated angle from the axis (deg)."""
        e = self.estimator
        x = np.asarray(snapshot, complex)
        if x.shape != (e.num_elements,) or not math.isfinite(theta_deg):
            return
        a = e._steer(theta_deg)[0]
        s = self._fit(x, a)
        if not (abs(s) > 0 and np.all(np.isfinite(x))):
            return
        self._y.append(x / (s * a))
        self._s2.append(abs(s) ** 2)
        self._noise = None

    def noise_power(self):
        """sigma_n^2 per element (the snapshots' units), or NaN before min_hops hops."""
        if len(self._y) < self.min_hops:
            return math.nan
        if self._noise is None:
            y = np.array(self._y)
            g = np.median(y.real, axis=0) + 1j * np.median(y.imag, axis=0)
            # the residual of each hop around the pattern, its scale refitted (s' / s)
            c = (y @ g.conj()) / float(np.vdot(g, g).real)
            r2 = np.sum(np.abs(y - c[:, None] * g) ** 2, axis=1) * np.array(self._s2)
            self._noise = 2.0 * float(np.median(r2)) / self._median_chi2
        return self._noise

    def sigma_deg(self, snapshot, theta_deg):
        """The bearing noise (deg, at broadside) of one hop's snapshot, or NaN."""
        n2 = self.noise_power()
        if not math.isfinite(n2):
            return math.nan
        e = self.estimator
        x = np.asarray(snapshot, complex)
        if x.shape != (e.num_elements,) or not math.isfinite(theta_deg):
            return math.nan
        s2 = abs(self._fit(x, e._steer(theta_deg)[0])) ** 2
        if not s2 > 0:
            return math.nan
        sigma_psi = math.sqrt(n2 / (2.0 * s2) / self._sum_m2)
        return math.degrees(sigma_psi / self._kd)


def true_angle_from_axis_deg(p, rx, axis_deg):
    """What a ULA measures for a target at p: |angle from the axis| in [0, 180]."""
    a = geometry.angle_of_arrival_deg(p, rx, axis_deg)
    return np.abs((np.asarray(a) + 180.0) % 360.0 - 180.0)


def candidate_bearings_deg(theta_deg, axis_deg):
    """The two bearings (deg from the x axis) a ULA angle allows: (axis + theta, axis - theta)."""
    return (axis_deg + theta_deg, axis_deg - theta_deg)


def triangulate_rows(receivers_m, bearings_deg, min_angle_deg=2.0):
    """Each row of bearings_deg (N x L, deg from the x axis, NaN where a receiver has none)
    intersected as bearing lines from the L receivers (least squares for > 2).

    Returns positions (N, 2) and a mask of the rows that cross: two bearings at least, the two
    most different directions at least min_angle_deg apart, the point in front of every
    receiver (a positive range along its bearing)."""
    r = np.asarray(receivers_m, float).reshape(-1, 2)
    b = np.radians(np.asarray(bearings_deg, float).reshape(-1, len(r)))
    ok = np.isfinite(b)
    b = np.where(ok, b, 0.0)
    u = np.stack([np.cos(b), np.sin(b)], axis=2)                      # (N, L, 2)
    P = np.eye(2)[None, None] - u[..., :, None] * u[..., None, :]     # projectors off each line
    P[~ok] = 0.0
    A = P.sum(axis=1)
    c = np.einsum("nlij,lj->ni", P, r)
    cross = np.abs(u[:, :, None, 0] * u[:, None, :, 1] - u[:, :, None, 1] * u[:, None, :, 0])
    cross = np.where(ok[:, :, None] & ok[:, None, :], cross, 0.0)
    good = (ok.sum(axis=1) >= 2) & (cross.max(axis=(1, 2))
                                    >= math.sin(math.radians(min_angle_deg)))
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    det = np.where(good, det, 1.0)
    p = np.stack([(A[:, 1, 1] * c[:, 0] - A[:, 0, 1] * c[:, 1]) / det,
                  (A[:, 0, 0] * c[:, 1] - A[:, 1, 0] * c[:, 0]) / det], axis=1)
    ahead = np.einsum("nli,nli->nl", p[:, None, :] - r[None], u) > 0
    good &= np.all(ahead | ~ok, axis=1)
    p[~good] = np.nan
    return p, good


def triangulate(receivers_m, bearings_deg, min_angle_deg=2.0):
    """One intersection of bearing lines (triangulate_rows' rules): the position, or None."""
    r = np.asarray(receivers_m, float).reshape(-1, 2)
    b = np.asarray(bearings_deg, float).ravel()
    if len(b) != len(r):
        return None
    p, good = triangulate_rows(r, b[None], min_angle_deg)
    return p[0] if good[0] else None


class aoa_estimator(gr.basic_block):
    """GR block: gap-filled hops (``doppler``, gapfill.hop_to_pmt) in, the same
    dicts with ``aoa_deg`` (angle from the array axis, [0, 180], NaN without a
    snapshot) added out on ``aoa``."""

    def __init__(self, num_elements=8, spacing_m=0.081, axis_deg=0.0, carrier_hz=1.85e9,
                 method="beamscan"):
        gr.basic_block.__init__(self, name="aoa_estimator", in_sig=None, out_sig=None)
        self.log = grlog.BlockLog(self)
        self.estimator = AoaEstimator(num_elements, spacing_m, axis_deg, carrier_hz, method,
                                      log=self.log)
        self.message_port_register_in(pmt.intern("doppler"))
        self.message_port_register_out(pmt.intern("aoa"))
        self.set_msg_handler(pmt.intern("doppler"), self.handle_doppler)

    def handle_doppler(self, msg):
        try:
            hop = gapfill.hop_from_pmt(msg)
        except ValueError as e:
            self.log.warning("%s", e, key="bad doppler message")
            return
        theta = math.nan
        if hop.snapshot is not None and len(hop.snapshot) == self.estimator.num_elements:
            theta = self.estimator.estimate(hop.snapshot)
        out = pmt.dict_add(msg, pmt.intern("aoa_deg"), pmt.from_double(theta))
        self.message_port_pub(pmt.intern("aoa"), out)

    def stop(self):
        self.log.summary()
        return True
