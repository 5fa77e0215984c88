# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Array calibration from the direct path (docs/calibration.md).

The multicit_canceller publishes, per sub-CIT, the direct-path coefficient b_m of
every surveillance element on its ``direct_path`` message port. The direct path
reaches element m as b_m = g_m a_m(theta_eNB) c: g_m the element's complex gain
(LO phase, cable, front end), a_m the ULA steering vector towards the eNB, known
from the scenario (receiver, array axis and spacing, eNB position), c common to all
elements. So g_m / g_0 = (b_m / a_m) / (b_0 / a_0) from every sub-CIT;
:class:`DirectPathCalibrator` smooths it, follows retunes, and divides the AoA
snapshots by it.
"""

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import pmt

from . import geometry

ENDFIRE = "endfire"
WEAK = "weak direct path"
MISFIT = "model misfit"
SETTLING = "settling"


@dataclass
class DirectPathEstimate:
    """One ``direct_path`` message of the canceller (see multicit_canceller.h)."""
    time_s: float
    offset: int
    coefficients: np.ndarray   # complex, (M,)
    std_error: np.ndarray      # (M,), one-sigma complex error of each coefficient
    misfit: np.ndarray         # (M,), fraction the common delay profile does not explain
    lag_samples: int = 0
    delay_samples: float = 0.0

    @classmethod
    def from_pmt(cls, msg):
        def get(key, default=None):
            k = pmt.intern(key)
            if not pmt.dict_has_key(msg, k):
                if default is None:
                    raise ValueError(f"direct_path message without '{key}'")
                return default
            return pmt.dict_ref(msg, k, pmt.PMT_NIL)
        return cls(time_s=pmt.to_double(get("time_s")),
                   offset=int(pmt.to_uint64(get("offset"))),
                   coefficients=np.asarray(pmt.c32vector_elements(get("coefficients")), complex),
                   std_error=np.asarray(pmt.f32vector_elements(get("std_error")), float),
                   misfit=np.asarray(pmt.f32vector_elements(get("misfit")), float),
                   lag_samples=int(pmt.to_long(get("lag_samples", pmt.from_long(0)))),
                   delay_samples=pmt.to_double(get("delay_samples", pmt.from_double(0.0))))


@dataclass
class ArrayCalibration:
    """The current calibration of one array (what the tracker reads)."""
    time_s: float              # centre of the newest sub-CIT used
    gains: np.ndarray          # complex g_m / g_0, (M,): element 0 is 1
    residual: np.ndarray       # rms scatter of the per-sub-CIT g_m/g_0 around gains, relative
    expected_residual: np.ndarray  # the scatter the canceller's std_error predicts, relative
    phase_std_deg: np.ndarray  # standard error of arg(gains) (deg): residual / sqrt(n)
    misfit: np.ndarray         # mean of the canceller's per-element misfit
    sub_cits: int              # sub-CITs averaged since the last restart
    restarts: int              # steps (retunes) detected so far
    valid: bool                # use it (else pass the snapshots through and say why)
    reason: str = ""           # "" or endfire / weak direct path / model misfit / settling
    enb_angle_from_axis_deg: float = math.nan
    coefficient_snr_db: np.ndarray = field(default_factory=lambda: np.zeros(0))


class DirectPathCalibrator:
    """Each element's complex gain relative to element 0, from the canceller's direct path.

    Parameters
    ----------
    num_elements, spacing_m, carrier_hz : the ULA (geometry.steering_vector's model).
    enb_angle_from_axis_deg : angle of the eNB seen from the array, from its axis (deg),
        e.g. geometry.angle_of_arrival_deg(illuminator_m, receiver_m, axis_deg); see
        :meth:`from_geometry`.
    window_sub_cits : sub-CITs averaged (the newest ones since the last restart; 20 at
        T_c = 0.25 s is 5 s). Inverse-variance weighted per element.
    min_sub_cits : sub-CITs before the calibration is valid (3).
    step_sigma : a sub-CIT whose g_m/g_0 departs from the current estimate by more than
        step_sigma times the element's scatter (measured, or predicted by std_error,
        whichever is larger) and by more than step_min_relative, on any element, is a
        step candidate; a second consecutive one agreeing with it restarts the estimate
        from the two (a retune: new LO phases). One outlier alone is dropped.
    step_min_relative : floor of that threshold, relative |delta g| / |g| (0.05 = 2.9 deg):
        steps below it do not matter for the AoA and clutter scatter never reaches it.
    min_coefficient_snr_db : a sub-CIT is used only if every element's |b_m|^2 /
        std_error^2 reaches it (10 dB: a per-sub-CIT phase error of 13 deg rms; below,
        the canceller's common delay profile is itself fitted on noise).
    max_phase_std_deg : valid only while every element's phase standard error
        (residual / sqrt(n), rad -> deg) is below this (1 deg: a bias of a few hundredths
        of a degree on the AoA of an 8-element half-wavelength array); otherwise
        reason = "weak direct path".
    max_misfit : valid only while the mean canceller misfit of every element is below
        this (0.1: clutter or multipath within ~3 samples of the direct path, from other
        directions, carries 10 % of the direct path's window power); else "model misfit".
    expected_lag_samples : the direct path's lag in the canceller's taps (the
        reference-to-surveillance delay: cables, receiver offsets), or None. When given,
        sub-CITs whose dominant lag is more than max_lag_error_samples away are not used
        (the dominant tap is then a clutter path: the direct path is blocked or weaker
        than a reflection, and its steering vector does not apply).
    max_lag_error_samples : see expected_lag_samples (1).
    min_angle_from_axis_deg : the eNB must be at least this far from the array's endfire
        (20 deg). Within it the calibration is flagged (reason "endfire") and not applied:
        a single-direction calibration only holds for the echoes where the element
        responses are the ones measured at the eNB's direction, and near endfire they are
        not (element patterns of a ULA of patches and the coupling between neighbours
        change fastest there, and the direct path arrives through the pattern's edge,
        weak and mixed with ground and mast reflections); an eNB above the array's plane
        also shifts the cone angle a ULA measures most near endfire (cos psi = cos el
        cos az), so the known steering vector is wrong there first.
    """

    def __init__(self, num_elements, spacing_m, carrier_hz, enb_angle_from_axis_deg,
                 window_sub_cits=20, min_sub_cits=3, step_sigma=6.0, step_min_relative=0.05,
                 min_coefficient_snr_db=10.0, max_phase_std_deg=1.0, max_misfit=0.1,
                 expected_lag_samples=None, max_lag_error_samples=1.0,
                 min_angle_from_axis_deg=20.0):
        if int(num_elements) < 2:
            raise ValueError(f"num_elements must be >= 2 to calibrate, got {num_elements}")
        if not (math.isfinite(spacing_m) and spacing_m > 0):
            raise ValueError(f"spacing_m must be positive, got {spacing_m}")
        if not math.isfinite(enb_angle_from_axis_deg):
            raise ValueError(f"enb_angle_from_axis_deg must be finite, "
                             f"got {enb_angle_from_axis_deg}")
        if int(window_sub_cits) < 1 or int(min_sub_cits) < 1:
            raise ValueError("window_sub_cits and min_sub_cits must be >= 1")
        self.num_elements = int(num_elements)
        self.spacing_m = float(spacing_m)
        self.wavelength = geometry.wavelength_m(carrier_hz)
        th = abs(float(enb_angle_from_axis_deg)) % 360.0
        self.enb_angle_from_axis_deg = 360.0 - th if th > 180.0 else th  # [0, 180]
        self.window_sub_cits = int(window_sub_cits)
        self.min_sub_cits = int(min_sub_cits)
        self.step_sigma = float(step_sigma)
        self.step_min_relative = float(step_min_relative)
        self.min_coefficient_snr_db = float(min_coefficient_snr_db)
        self.max_phase_std_deg = float(max_phase_std_deg)
        self.max_misfit = float(max_misfit)
        self.min_angle_from_axis_deg = float(min_angle_from_axis_deg)
        self.expected_lag_samples = (None if expected_lag_samples is None
                                     else float(expected_lag_samples))
        self.max_lag_error_samples = float(max_lag_error_samples)
        self.steering = geometry.steering_vector(self.enb_angle_from_axis_deg,
                                                 self.num_elements, self.spacing_m,
                                                 self.wavelength)
        self.endfire = min(self.enb_angle_from_axis_deg,
                           180.0 - self.enb_angle_from_axis_deg) < self.min_angle_from_axis_deg
        self.restarts = 0
        self.rejected = 0  # sub-CITs not used: weak, off the expected lag, wrong size
        self._history = deque(maxlen=self.window_sub_cits)  # (rel, sigma_rel, misfit)
        self._pending = None
        self._weak = False  # the newest sub-CIT was below min_coefficient_snr_db
        self._calibration = self._make(math.nan)

    @classmethod
    def from_geometry(cls, receiver_m, axis_deg, illuminator_m, num_elements, spacing_m,
                      carrier_hz, **kw):
        """From the scenario's receiver position, array axis and eNB position."""
        th = float(geometry.angle_of_arrival_deg(illuminator_m, receiver_m, axis_deg))
        return cls(num_elements, spacing_m, carrier_hz, th, **kw)

    @property
    def calibration(self):
        return self._calibration

    def restart(self):
        """Forget the estimate (e.g. on a tune command or an rx_freq tag)."""
        self._history.clear()
        self._pending = None
        self.restarts += 1
        self._calibration = self._make(self._calibration.time_s)

    def update(self, msg):
        """Take one ``direct_path`` message (PMT dict or DirectPathEstimate); returns the
        current :class:`ArrayCalibration`."""
        e = msg if isinstance(msg, DirectPathEstimate) else DirectPathEstimate.from_pmt(msg)
        b = np.asarray(e.coefficients, complex)
        sd = np.asarray(e.std_error, float)
        off_lag = (self.expected_lag_samples is not None and
                   abs(e.delay_samples - self.expected_lag_samples) > self.max_lag_error_samples)
        if (b.shape != (self.num_elements,) or sd.shape != b.shape or off_lag
                or not np.all(np.isfinite(b))):
            self.rejected += 1
            return self._calibration
        snr = np.abs(b) ** 2 / np.maximum(sd, 1e-30) ** 2
        self._weak = not np.all(snr >= 10 ** (self.min_coefficient_snr_db / 10))
        if self._weak:
            self.rejected += 1
            self._calibration = self._make(e.time_s, snr)
            return self._calibration
        z = b / self.steering
        rel = z / z[0]
        # relative errors add: |d(z_m/z_0)| / |z_m/z_0| ~ sqrt(e_m^2 + e_0^2)
        er = sd / np.abs(b)
        sigma_rel = np.sqrt(er ** 2 + er[0] ** 2)
        sigma_rel[0] = 0.0
        sample = (rel, sigma_rel, np.asarray(e.misfit, float))
        if self._history:
            g = self._mean()
            scatter = self._scatter(g)
            thr = np.maximum(self.step_sigma * np.maximum(scatter, sigma_rel),
                             self.step_min_relative)
            if np.any(np.abs(rel - g) / np.abs(g) > thr):
                if self._pending is not None and np.all(
                        np.abs(rel - self._pending[0]) / np.abs(self._pending[0]) <= thr):
                    first = self._pending
                    self.restart()
                    self._history.append(first)
                    self._history.append(sample)
                else:
                    self._pending = sample  # one outlier is not a step
                self._calibration = self._make(e.time_s, snr)
                return self._calibration
        self._pending = None
        self._history.append(sample)
        self._calibration = self._make(e.time_s, snr)
        return self._calibration

    def apply(self, snapshots):
        """Calibrated snapshots x_m / g_m (last axis = element); unchanged when the
        calibration is not valid."""
        x = np.asarray(snapshots, complex)
        c = self._calibration
        if not c.valid:
            return x
        return x / c.gains

    # -- internals
    def _mean(self):
        rel = np.array([h[0] for h in self._history])
        sig = np.array([h[1] for h in self._history])
        w = 1.0 / np.maximum(sig, 1e-6) ** 2
        return np.sum(w * rel, axis=0) / np.sum(w, axis=0)

    def _scatter(self, g):
        rel = np.array([h[0] for h in self._history])
        if len(rel) < 2:
            return np.zeros(self.num_elements)
        return np.sqrt(np.sum(np.abs(rel - g) ** 2, axis=0) / (len(rel) - 1)) / np.abs(g)

    def _make(self, time_s, snr=None):
        M = self.num_elements
        n = len(self._history)
        snr_db = (10 * np.log10(np.maximum(snr, 1e-30)) if snr is not None
                  else np.full(M, math.nan))
        if n == 0:
            return ArrayCalibration(time_s, np.ones(M, complex), np.full(M, math.nan),
                                    np.full(M, math.nan), np.full(M, math.nan),
                                    np.full(M, math.nan), 0, self.restarts, False,
                                    ENDFIRE if self.endfire else WEAK if self._weak
                                    else SETTLING,
                                    self.enb_angle_from_axis_deg, snr_db)
        g = self._mean()
        scatter = self._scatter(g)
        expected = np.sqrt(np.mean(np.array([h[1] for h in self._history]) ** 2, axis=0))
        misfit = np.mean(np.array([h[2] for h in self._history]), axis=0)
        # the scatter (measured when there are a few sub-CITs, else predicted) over sqrt(n)
        spread = scatter if n >= 3 else np.maximum(scatter, expected)
        phase_std = np.degrees(spread / math.sqrt(n))
        reason = ""
        if self.endfire:
            reason = ENDFIRE
        elif n < self.min_sub_cits:
            reason = WEAK if self._weak else SETTLING
        elif np.any(phase_std > self.max_phase_std_deg):
            reason = WEAK
        elif np.any(misfit > self.max_misfit):
            reason = MISFIT
        return ArrayCalibration(time_s, g, scatter, expected, phase_std, misfit, n,
                                self.restarts, reason == "", reason,
                                self.enb_angle_from_axis_deg, snr_db)
