# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Doppler smoothing per receiver: a Kalman filter (filterpy) on [f, f_dot].

Model: constant Doppler rate with white Doppler acceleration (filterpy's
``Q_discrete_white_noise``), measurement = the gap-filled Doppler.

* R, the measurement variance: the CAF's Doppler resolution is 1/window =
  2 Hz; the refined peak of one cell is uniform within +-1 Hz at worst, so
  sigma = 2 / sqrt(12) = 0.58 Hz. The default ``sigma_hz=0.5`` takes that,
  rounded down because the detector refines the peak.
* Q, the process noise (``Q_discrete_white_noise``: piecewise-constant white
  Doppler acceleration of standard deviation ``accel_sigma_hz_per_s2``): the
  bistatic Doppler scales velocity by |u_t + u_r| / lambda <= 2 / lambda
  (12.3 Hz per m/s at 1.85 GHz); a drone entering a turn (4 m/s on a 3-4 m
  radius) takes on ~5 m/s^2 within a fraction of a second, i.e. a Doppler
  acceleration of ~ 12.3 * 5 = 60 Hz/s^2. The default 100 Hz/s^2 covers that
  with margin: on noise-free turns the smoother's lag bias stays below 1 cm of
  track, while 0.2-0.3 Hz white noise is still averaged down ~3x
  (docs/tracking.md has the measured trade-off; 40 Hz/s^2 left 2 cm of bias).

Offline (``smooth``): forward filter then RTS over the whole record.
Online (``DopplerSmoother.push``): forward filter, optionally a fixed-lag RTS
over the last ``lag_hops`` hops (output delayed by lag_hops).
"""

import dataclasses
import importlib.util
import math

import numpy as np
import pmt
from gnuradio import gr

from .. import grlog
from . import gapfill


def _check(sigma_hz, accel):
    if not (math.isfinite(sigma_hz) and sigma_hz > 0):
        raise ValueError(f"sigma_hz must be positive, got {sigma_hz}")
    if not (math.isfinite(accel) and accel > 0):
        raise ValueError(f"accel_sigma_hz_per_s2 must be positive, got {accel}")


if importlib.util.find_spec("filterpy") is None:  # fail at import, not in a running flowgraph
    raise ImportError("gr-bistatic needs filterpy (pip install filterpy==2.0.0, see README.md)")


def _filterpy():
    """filterpy's pieces, imported at the first filter step rather than with the module:
    filterpy.kalman pulls in scipy.stats (0.2-0.3 s), and a flowgraph should not wait for it
    before its first sample."""
    from filterpy.common import Q_discrete_white_noise
    from filterpy.kalman import KalmanFilter
    return KalmanFilter, Q_discrete_white_noise


class DopplerKalman:
    """Plain Kalman filter on [f, f_dot] of one receiver's Doppler."""

    def __init__(self, sigma_hz=0.5, accel_sigma_hz_per_s2=100.0):
        _check(sigma_hz, accel_sigma_hz_per_s2)
        self.sigma_hz = float(sigma_hz)
        self.accel = float(accel_sigma_hz_per_s2)
        self.kf = None
        self.t = None

    def _mats(self, dt):
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = _filterpy()[1](dim=2, dt=dt, var=self.accel ** 2)
        return F, Q

    def step(self, t, f_hz, weight=1.0):
        """Filter one measurement at time t; returns (x, P, F, Q) after the update.

        weight < 1 inflates R (interpolated / extrapolated hops are weak data).
        A non-finite f only predicts.
        """
        if self.kf is None:
            kf = _filterpy()[0](dim_x=2, dim_z=1)
            kf.x = np.array([[f_hz if math.isfinite(f_hz) else 0.0], [0.0]])
            # start: the first measurement, Doppler rate unknown within a drone's
            kf.P = np.diag([self.sigma_hz ** 2, 40.0 ** 2])
            kf.H = np.array([[1.0, 0.0]])
            self.kf, self.t = kf, t
            F, Q = self._mats(0.0)
            return kf.x.copy(), kf.P.copy(), F, Q
        dt = max(t - self.t, 0.0)
        self.t = t
        F, Q = self._mats(dt)
        self.kf.F, self.kf.Q = F, Q
        self.kf.predict()
        if math.isfinite(f_hz):
            self.kf.R = np.array([[self.sigma_hz ** 2 / max(weight, 1e-6)]])
            self.kf.update(np.array([[f_hz]]))
        return self.kf.x.copy(), self.kf.P.copy(), F, Q

    def rts(self, xs, Ps, Fs, Qs):
        """RTS smoothing of stored filter outputs (filterpy's; F[k] maps k-1 to k)."""
        if len(xs) < 2:
            return np.array(xs), np.array(Ps)
        xs, Ps, _, _ = self.kf.rts_smoother(np.array(xs), np.array(Ps), Fs=list(Fs), Qs=list(Qs))
        return xs, Ps


def weight_of(flags):
    """Measurement weight from gap-fill flags: interpolated hops carry little news."""
    if "extrapolated" in flags:
        return 0.05
    if "interpolated" in flags:
        return 0.25
    return 1.0


def smooth(times_s, doppler_hz, flags=None, sigma_hz=0.5, accel_sigma_hz_per_s2=100.0,
           rts=True):
    """Offline: filter (and RTS-smooth) a whole Doppler record; returns (f, f_dot) arrays."""
    t = np.asarray(times_s, float)
    f = np.asarray(doppler_hz, float)
    if len(t) == 0:
        return np.zeros(0), np.zeros(0)
    k = DopplerKalman(sigma_hz, accel_sigma_hz_per_s2)
    xs, Ps, Fs, Qs = [], [], [], []
    for i in range(len(t)):
        w = weight_of(flags[i]) if flags is not None else 1.0
        x, P, F, Q = k.step(t[i], f[i], w)
        xs.append(x), Ps.append(P), Fs.append(F), Qs.append(Q)
    if rts:
        xs, _ = k.rts(xs, Ps, Fs, Qs)
    xs = np.asarray(xs).reshape(len(t), 2)
    return xs[:, 0], xs[:, 1]


class DopplerSmoother:
    """Online smoother of gap-filled hops: ``push(records.Hop) -> [smoothed records.Hop]``.

    lag_hops = 0: filtered estimate, no delay; > 0: fixed-lag RTS, output delayed
    by lag_hops hops. ``flush()`` at the end smooths and returns the rest.
    """

    def __init__(self, sigma_hz=0.5, accel_sigma_hz_per_s2=100.0, lag_hops=0):
        if int(lag_hops) < 0:
            raise ValueError(f"lag_hops must be >= 0, got {lag_hops}")
        self.kalman = DopplerKalman(sigma_hz, accel_sigma_hz_per_s2)
        self.lag = int(lag_hops)
        self._buf = []   # (hop, x, P, F, Q) of the last lag+1 hops

    def _out(self, hop, x):
        return dataclasses.replace(hop, doppler_hz=float(x[0]),
                                   flags=tuple(hop.flags) + ("smoothed",))

    def push(self, hop):
        x, P, F, Q = self.kalman.step(hop.time_s, hop.doppler_hz, weight_of(hop.flags))
        self._buf.append((hop, x, P, F, Q))
        if self.lag == 0:
            self._buf = []
            return [self._out(hop, x.ravel())]
        if len(self._buf) <= self.lag:
            return []
        xs, _ = self.kalman.rts(*[[b[i] for b in self._buf] for i in range(1, 5)])
        oldest = self._buf.pop(0)
        return [self._out(oldest[0], np.asarray(xs[0]).ravel())]

    def flush(self):
        if not self._buf:
            return []
        xs, _ = self.kalman.rts(*[[b[i] for b in self._buf] for i in range(1, 5)])
        out = [self._out(b[0], np.asarray(x).ravel()) for b, x in zip(self._buf, xs)]
        self._buf = []
        return out


class doppler_smoother(gr.basic_block):
    """GR block: gap-filled hops in on ``doppler``, smoothed hops out on ``doppler``.

    Input and output are the hop PMT dicts of gapfill.hop_to_pmt; the output's
    doppler_hz is the Kalman estimate and its flags gain ``smoothed``. A hop
    flagged ``eos`` is not expected; call flush() from Python if needed.
    """

    def __init__(self, sigma_hz=0.5, accel_sigma_hz_per_s2=100.0, lag_hops=0):
        gr.basic_block.__init__(self, name="doppler_smoother", in_sig=None, out_sig=None)
        self.log = grlog.BlockLog(self)
        self.smoother = DopplerSmoother(sigma_hz, accel_sigma_hz_per_s2, lag_hops)
        self.message_port_register_in(pmt.intern("doppler"))
        self.message_port_register_out(pmt.intern("doppler"))
        self.set_msg_handler(pmt.intern("doppler"), self.handle_doppler)

    def handle_doppler(self, msg):
        try:
            hop = gapfill.hop_from_pmt(msg)
        except ValueError as e:
            self.log.warning("%s", e, key="bad doppler message")
            return
        if not math.isfinite(hop.time_s) or not math.isfinite(hop.doppler_hz):
            self.log.warning("non-finite hop ignored")
            return
        for h in self.smoother.push(hop):
            self.message_port_pub(pmt.intern("doppler"), gapfill.hop_to_pmt(h))

    def stop(self):
        self.log.summary()
        return True
