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
from gnuradio import gr

from . import geometry

# a valid calibration is applied only when some element's phase reaches this (deg): below it
# an element may stay this far off (DirectPathCalibrator's min_correction_deg)
MIN_CORRECTION_DEG = 3.0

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
    since_s: float = math.nan  # centre of the oldest sub-CIT since the last restart (the tune)
    # valid, and some element's phase at least min_correction_deg: the gains are applied
    # (a valid calibration below it says the array is aligned as well as it can tell)
    applied: bool = False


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
    min_correction_deg : a valid calibration is applied only when some element's phase
        |arg g_m| reaches this (3 deg); below it the snapshots pass unchanged (still
        calibrated: the array is aligned to within what the calibration can tell). Clutter
        within ~2 samples of the direct path biases the estimate (not separable at this
        bandwidth): on the campaign's ideal arrays it came out 0.2-3.1 deg off, and dividing
        by it biased their bearings by up to 0.36 deg (a known-start track on 4-element
        arrays 0.004 -> 0.061 m); an array 3 deg off loses about as much uncorrected.
    """

    def __init__(self, num_elements, spacing_m, carrier_hz, enb_angle_from_axis_deg,
                 window_sub_cits=20, min_sub_cits=3, step_sigma=6.0, step_min_relative=0.05,
                 min_coefficient_snr_db=10.0, max_phase_std_deg=1.0, max_misfit=0.1,
                 expected_lag_samples=None, max_lag_error_samples=1.0,
                 min_angle_from_axis_deg=20.0, min_correction_deg=MIN_CORRECTION_DEG):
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
        self.min_correction_deg = float(min_correction_deg)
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
        self._history = deque(maxlen=self.window_sub_cits)  # (rel, sigma_rel, misfit, time_s)
        self._pending = None
        self._weak = False  # the newest sub-CIT was below min_coefficient_snr_db
        self._since_s = math.nan
        self._calibration = self._make(math.nan)

    @classmethod
    def from_geometry(cls, receiver_m, axis_deg, illuminator_m, num_elements, spacing_m,
                      carrier_hz, **kw):
        """From the scenario's receiver position (element 0), array axis and eNB position:
        the eNB's direction seen from the array centre, as the phase slope across the
        elements measures it (tracking/links.py, Link.aoa_rx)."""
        centre = geometry.array_centre(receiver_m, num_elements, spacing_m, axis_deg)
        th = float(geometry.angle_of_arrival_deg(illuminator_m, centre, axis_deg))
        return cls(num_elements, spacing_m, carrier_hz, th, **kw)

    @property
    def calibration(self):
        return self._calibration

    def restart(self):
        """Forget the estimate (e.g. on a tune command or an rx_freq tag)."""
        self._history.clear()
        self._pending = None
        self._since_s = math.nan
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
        sample = (rel, sigma_rel, np.asarray(e.misfit, float), float(e.time_s))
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
                    self._since_s = first[3]
                    self._history.append(first)
                    self._history.append(sample)
                else:
                    self._pending = sample  # one outlier is not a step
                self._calibration = self._make(e.time_s, snr)
                return self._calibration
        self._pending = None
        if not self._history:
            self._since_s = sample[3]
        self._history.append(sample)
        self._calibration = self._make(e.time_s, snr)
        return self._calibration

    def apply(self, snapshots):
        """Calibrated snapshots x_m / g_m (last axis = element); unchanged when the
        calibration is not valid."""
        x = np.asarray(snapshots, complex)
        c = self._calibration
        if not c.applied:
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
        applied = reason == "" and bool(
            np.max(np.abs(np.degrees(np.angle(g)))) >= self.min_correction_deg)
        return ArrayCalibration(time_s, g, scatter, expected, phase_std, misfit, n,
                                self.restarts, reason == "", reason,
                                self.enb_angle_from_axis_deg, snr_db, self._since_s, applied)


class direct_path_calibrator(gr.basic_block):
    """GR block: one receiver's array calibration from its canceller's direct path, applied
    to its detector's snapshots (docs/calibration.md).

    Message inputs: ``direct_path`` (the multicit_canceller's port), ``detections`` (the
    caf_detector's). Message output ``detections``: the same dicts with every snapshot
    divided by the element gains, and ``array_calibrated`` added (detection.py): True when
    the snapshots are calibrated, False when the calibration is not valid (endfire, weak
    direct path, model misfit, settling): the snapshots then pass unchanged and the tracker
    down-weights their bearings.

    A hop centred at t takes the calibration after the newest sub-CIT centred at or before t:
    causal, and the same in every run whatever order the two ports' messages are handled in.
    A hop waits until a sub-CIT after it has been taken (the canceller runs ~0.5 s ahead of
    the detector, so it rarely waits), or until the streams end; at most MAX_HELD hops wait.
    The hops before the first valid calibration (settling: the first ~0.6 s) wait for it, for
    at most SETTLE_SUB_CITS sub-CITs, and take it: the gains are those of the whole tune.

    num_elements, spacing_m, carrier_hz: the ULA; receiver_m, axis_deg, illuminator_m: the
    scenario's receiver (element 0), array axis (deg) and eNB position (m). hop_s, window_s:
    the detector's (caf_detector.hop_s(), window_s()): a hop's time on the canceller's clock
    (seconds from its first input item, the direct_path messages' time_s) is then its window
    centre (hop_index + 1) hop_s - window_s / 2, also when the detector's time_s is device
    time (rx_time); 0: the detections' time_s is taken as is (streams without rx_time).
    enabled: False
    (or fewer than 2 elements) passes the detections through unchanged, without
    ``array_calibrated`` (the bearings are then trusted as the tracker is configured). Other
    keyword arguments: DirectPathCalibrator's. Logs the endfire geometry once at start, once
    when the calibration becomes valid (gains and residual per element) or stops being valid
    (the reason), every retune, and the final gains and residuals at stop().
    """

    MAX_HELD = 64
    # sub-CITs the hops wait for the first valid calibration (3 s at T_c = 0.25 s): a
    # direct path too weak for it does not delay the hops longer
    SETTLE_SUB_CITS = 12

    def __init__(self, num_elements=4, spacing_m=0.081, carrier_hz=1.85e9,
                 receiver_m=(0.0, 0.0), axis_deg=0.0, illuminator_m=(100.0, 100.0), enabled=True,
                 hop_s=0.0, window_s=0.0, **kw):
        gr.basic_block.__init__(self, name="direct_path_calibrator", in_sig=None, out_sig=None)
        from . import grlog
        self.log = grlog.BlockLog(self)
        self.calibrator = None
        if enabled and int(num_elements) >= 2:
            self.calibrator = DirectPathCalibrator.from_geometry(
                receiver_m, axis_deg, illuminator_m, num_elements, spacing_m, carrier_hz, **kw)
        # (sub-CIT centre, calibration after it) of the newest direct_path messages
        self._history = deque(maxlen=256)
        self.hop_s, self.window_s = float(hop_s), float(window_s)
        self._held = deque()   # (time_s, detections message) waiting for a later sub-CIT
        # the first valid calibration of the first tune: the hops before it wait for it and
        # take it (the gains are those of the whole tune; at T_c = 0.25 s the first 0.6 s)
        self._first_valid = None
        self._valid = None     # validity last logged
        self._endfire_said = False
        self.calibrated_hops = 0
        self.uncalibrated_hops = 0
        self.message_port_register_in(pmt.intern("direct_path"))
        self.message_port_register_in(pmt.intern("detections"))
        self.message_port_register_out(pmt.intern("detections"))
        self.set_msg_handler(pmt.intern("direct_path"), self.handle_direct_path)
        self.set_msg_handler(pmt.intern("detections"), self.handle_detections)
        # GNU Radio ends a message-only block at its FIRST upstream "done": the canceller
        # ends before the detector, whose last hops (and "eos") must still pass
        self._upstream_done = 0
        self.set_msg_handler(pmt.intern("system"), self.handle_system)

    def handle_system(self, msg):
        if pmt.is_pair(msg) and pmt.eqv(pmt.car(msg), pmt.intern("done")):
            self._upstream_done += 1
            if self._upstream_done < 2:
                return
            for name, handler in (("direct_path", self.handle_direct_path),
                                  ("detections", self.handle_detections)):
                port = pmt.intern(name)
                while (queued := self.gateway.delete_head_nowait(port)) is not None:
                    handler(queued)
            self._release(everything=True)
        self.system_handler(msg)

    def start(self):
        self._upstream_done = 0
        c = self.calibrator
        if c is not None and c.endfire and not self._endfire_said:
            self._endfire_said = True
            self.log.warning("eNB %.1f deg from the array axis (within %.0f deg of endfire): "
                             "no calibration from the direct path; this receiver's bearings "
                             "are down-weighted", c.enb_angle_from_axis_deg,
                             c.min_angle_from_axis_deg)
        return True

    def handle_direct_path(self, msg):
        if self.calibrator is None:
            return
        before = self.calibrator.restarts
        try:
            e = msg if isinstance(msg, DirectPathEstimate) else DirectPathEstimate.from_pmt(msg)
            cal = self.calibrator.update(e)
        except (ValueError, RuntimeError, TypeError) as err:
            self.log.warning("%s", err, key="bad direct_path message")
            return
        self._history.append((float(e.time_s), cal))
        if cal.valid and self._first_valid is None and self.calibrator.restarts == 0:
            self._first_valid = cal
        if self.calibrator.restarts != before:
            self.log.info("element gains stepped at %.2f s (a retune): calibration restarted",
                          cal.since_s)
        if cal.valid != self._valid and not self.calibrator.endfire:
            if cal.valid:
                self.log.info("calibrated at %.2f s from %d sub-CITs: %s%s", cal.time_s,
                              cal.sub_cits, self.describe(cal),
                              "" if cal.applied else
                              f" (aligned within {self.calibrator.min_correction_deg:g} deg: "
                              f"not applied)")
            elif self._valid:
                self.log.warning("calibration not valid at %.2f s (%s): bearings down-weighted",
                                 cal.time_s, cal.reason, key=f"calibration {cal.reason}")
            self._valid = cal.valid
        self._release()

    def calibration_at(self, time_s):
        """The calibration after the newest sub-CIT centred at or before time_s, or None;
        before the first valid calibration of the first tune, that one."""
        first = self._first_valid
        if first is not None and time_s < first.time_s:
            return first
        for t, cal in reversed(self._history):
            if t <= time_s + 1e-9:
                return cal
        return None

    def handle_detections(self, msg):
        if self.calibrator is None or not pmt.is_dict(msg):
            self.message_port_pub(pmt.intern("detections"), msg)
            return
        self._held.append((self._stream_time_s(msg), msg))
        self._release()

    def _stream_time_s(self, msg):
        """The hop's window centre on the canceller's clock (NaN if the message has none)."""
        if self.hop_s > 0:
            k = pmt.dict_ref(msg, pmt.intern("hop_index"), pmt.PMT_NIL)
            if pmt.is_integer(k) or pmt.is_uint64(k):
                k = pmt.to_uint64(k) if pmt.is_uint64(k) else pmt.to_long(k)
                return (k + 1) * self.hop_s - 0.5 * self.window_s
        t = pmt.dict_ref(msg, pmt.intern("time_s"), pmt.PMT_NIL)
        return pmt.to_double(t) if pmt.is_real(t) else math.nan

    def _release(self, everything=False):
        newest = self._history[-1][0] if self._history else -math.inf
        while self._held:
            t, msg = self._held[0]
            # a hop without a time goes out with the one before it; before the first valid
            # calibration a hop waits for it (an endfire array never gets one)
            settling = self._first_valid is None and not self.calibrator.endfire and \
                self.calibrator.restarts == 0 and len(self._history) < self.SETTLE_SUB_CITS
            if not (everything or len(self._held) > self.MAX_HELD or not math.isfinite(t)
                    or (newest > t and not settling)):
                break
            self._held.popleft()
            self._publish(msg, self.calibration_at(t) if math.isfinite(t) else None)

    def _publish(self, msg, cal):
        ok = cal is not None and cal.valid
        key = pmt.intern("snapshots")
        snaps = pmt.dict_ref(msg, key, pmt.PMT_NIL)
        M = self.calibrator.num_elements
        if ok and cal.applied and pmt.is_c32vector(snaps) and pmt.length(snaps) % M == 0 and pmt.length(snaps):
            x = np.asarray(pmt.c32vector_elements(snaps), np.complex64).reshape(-1, M)
            x = (x / cal.gains).astype(np.complex64).ravel()
            msg = pmt.dict_add(msg, key, pmt.init_c32vector(len(x), x.tolist()))
        if ok:
            self.calibrated_hops += 1
        else:
            self.uncalibrated_hops += 1
        msg = pmt.dict_add(msg, pmt.intern("array_calibrated"), pmt.from_bool(bool(ok)))
        self.message_port_pub(pmt.intern("detections"), msg)

    @staticmethod
    def describe(cal):
        """Gains (dB, deg) and residual (deg rms per sub-CIT) per element, one line."""
        g = cal.gains
        res = np.degrees(np.nan_to_num(cal.residual))
        return ", ".join(f"e{m} {20 * math.log10(abs(g[m])):+.2f} dB "
                         f"{math.degrees(np.angle(g[m])):+.1f} deg (residual {res[m]:.2f} deg)"
                         for m in range(1, len(g)))

    def stop(self):
        if self.calibrator is not None:
            self._release(everything=True)
            c = self.calibrator.calibration
            if c.sub_cits:
                self.log.info("final: %s; %d sub-CITs, %d retune(s), %d hops calibrated, "
                              "%d not%s", self.describe(c), c.sub_cits, c.restarts,
                              self.calibrated_hops, self.uncalibrated_hops,
                              f" ({c.reason})" if c.reason else "")
        self.log.summary()
        return True
