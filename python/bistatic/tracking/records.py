# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The records that pass between the tracking stages, in pipeline order.

* :class:`Detections` (detection.py decodes it from the detector's PMT message): one hop of
  one receiver's CAF detections.
* :class:`Candidates`: every detection of a hop, kept beside the gap filler's estimate for a
  method that associates detections itself (fusion); their AoA is added by the engine.
* :class:`Hop`: one receiver's Doppler estimate at one hop (gap filler, Doppler smoother or
  the highest peak for the baseline), with the snapshot of the chosen detection.
* :class:`Sample`: one receiver at one time of the engine's common grid (hops interpolated).
* :class:`DopplerMeasurement`, :class:`AoaMeasurement`, :class:`DetectionSet`: what the
  fusion EKF updates with.
* :class:`TrackRow`: one row of the track (track_sink writes it as CSV and PMT).

A track belongs to one mover: several movers are several trackers (or one engine per mover)
writing rows of the same type.
"""

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np


def is_filled(flags):
    """Whether flags mark a miss the gap filler bridged (interpolated, extrapolated)."""
    return "interpolated" in flags or "extrapolated" in flags


@dataclass
class Detections:
    """One hop's detection set of one receiver (the detector's message, detection.py)."""

    receiver: str
    time_s: float
    hop_index: int = 0
    valid: bool = True
    flags: tuple = ()
    doppler_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    magnitude: np.ndarray = field(default_factory=lambda: np.zeros(0))
    threshold: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snr_db: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delay_samples: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    baseline_doppler_hz: float = math.nan
    baseline_magnitude: float = 0.0
    snapshots: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), dtype=np.complex64))
    # the receiver's array calibration (calibration.direct_path_calibrator): True calibrated,
    # False not (its bearings are down-weighted), None no calibrator
    array_calibrated: Optional[bool] = None

    @property
    def count(self):
        return len(self.doppler_hz)

    @property
    def num_elements(self):
        return self.snapshots.shape[1]


@dataclass
class Candidates:
    """Every finite detection of one hop: Doppler (Hz), |R| and the element snapshots (None
    when the detector sent none); aoa_deg (angle from the array axis, one per detection) is
    filled by the engine for the fusion method."""

    doppler_hz: np.ndarray
    snapshots: Optional[np.ndarray]
    magnitude: np.ndarray
    aoa_deg: Optional[np.ndarray] = None


@dataclass
class Hop:
    """One receiver's Doppler at one hop.

    flags: single, averaged, interpolated, extrapolated, gated, reacquired, before_start,
    invalid, after_time_backwards, notch, notch_crossing, notch_one_sided, ghost_rewritten,
    backward (gap filler), baseline_held,
    smoothed.
    count: detections in the hop; snapshot and magnitude: of the chosen detection (None and
    0 for a miss); aoa_deg: the engine's AoA of the snapshot (NaN without one);
    aoa_sigma_deg: its sigma when it differs from the tracker's aoa_sigma_deg (an
    uncalibrated array's), else NaN.
    """

    receiver: str
    time_s: float
    hop_index: int
    doppler_hz: float
    flags: tuple = ()
    count: int = 0
    snapshot: Optional[np.ndarray] = None
    magnitude: float = 0.0
    candidates: Optional[Candidates] = None
    aoa_deg: float = math.nan
    aoa_sigma_deg: float = math.nan

    @property
    def filled(self):
        """Whether the Doppler is a miss the gap filler bridged (interpolated, extrapolated)."""
        return is_filled(self.flags)


@dataclass
class Nearby:
    """The detections of the hop nearest a grid time (within half a hop), for association:
    their Doppler, AoA and |R|, and offset_s, the hop's time minus the grid time."""

    doppler_hz: np.ndarray
    aoa_deg: np.ndarray
    offset_s: float
    magnitude: np.ndarray


@dataclass
class Sample:
    """One receiver at one grid time: Doppler and AoA interpolated between its hops, the
    union of the two hops' flags, and the nearby detections (None if none or not kept);
    aoa_sigma_deg: the larger of the two hops' (NaN: the tracker's aoa_sigma_deg)."""

    doppler_hz: float
    flags: set
    aoa_deg: float
    nearby: Optional[Nearby] = None
    aoa_sigma_deg: float = math.nan

    @property
    def filled(self):
        """Whether the Doppler is a miss the gap filler bridged (interpolated, extrapolated)."""
        return is_filled(self.flags)


@dataclass
class DopplerMeasurement:
    """A Doppler for the EKF: receiver index, Hz, weight (R / weight), and offset_s (the
    measurement's time minus the step's; the constant velocity bridges it). interval_hz
    (lo, hi): the echo was in the detector's notch, all that is known is lo < f < hi
    (doppler_hz is then unused, weight scales the edges' variance, R / weight, 0: 1):
    (-notch, notch), or (0, notch) / (-notch, 0) when it went in and came out on that side."""

    receiver: int
    doppler_hz: float
    weight: float = 1.0
    offset_s: float = 0.0
    interval_hz: tuple = None


@dataclass
class AoaMeasurement:
    """An AoA for the EKF: receiver index, angle from the array axis (deg), offset_s, and
    sigma_deg (NaN: the EKF's aoa_sigma_deg; an uncalibrated array's is larger)."""

    receiver: int
    aoa_deg: float
    offset_s: float = 0.0
    sigma_deg: float = math.nan


@dataclass
class DetectionSet:
    """All of one receiver's nearby detections: the EKF updates with the one its prediction
    explains; doppler_at_t_hz / aoa_at_t_deg are the gap filler's values at the step time,
    used instead when they follow the same echo; aoa_sigma_deg as AoaMeasurement's sigma_deg."""

    receiver: int
    doppler_hz: np.ndarray
    aoa_deg: np.ndarray
    offset_s: float
    doppler_at_t_hz: float
    aoa_at_t_deg: float
    aoa_sigma_deg: float = math.nan


@dataclass
class TrackRow:
    """One track row: time (s), position (m), velocity (m/s), the Doppler used per receiver
    ({name: Hz}), flags (``<receiver>:<hop flag>``, start_from_aoa, singular_D, ...) and the
    absolute time (s: time_s + the tracker's time_origin_s, the streams' device time; None
    when unknown, then time_s)."""

    time_s: float
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    doppler_hz: dict = field(default_factory=dict)
    flags: tuple = ()
    abs_time_s: float = None
