# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Synthetic detections for the tracking tests and tests/bench/tracking_table.py (not a test
itself, not installed): the simulator's preset scenes (scene.preset_*), with detections made
exact at each CAF window centre plus the impairments asked for.

These detections come from the same geometry the tracker inverts (geometry.py, the array
centre): they test the tracking logic, not the physics; the end-to-end tests carry that.
"""

import math

import numpy as np

from gnuradio.bistatic import geometry, scene
from gnuradio.bistatic.tracking import aoa
from gnuradio.bistatic.tracking.links import make_links
from gnuradio.bistatic.tracking.records import Detections


def preset_receivers(num_elements=8, axes_deg=None):
    """The simulator's receivers (scene.preset_receivers) as the trackers' configuration;
    axes_deg: each array's axis instead of the preset's."""
    rec = [r.config() for r in scene.preset_receivers(num_elements)]
    for r, axis in zip(rec, axes_deg or ()):
        if r["array"]:
            r["array"]["axis_deg"] = float(axis)
    return rec


def preset_trajectory(name):
    """The simulator's flight (scene.preset_trajectory): 'u-shape' or 'triangle'."""
    return scene.preset_trajectory(name)


def synthesize_detections(receivers, traj, hop_s=0.05, window_s=0.5, doppler_sigma_hz=0.0,
                          p_false=0.0, p_miss=0.0, aoa_sigma_deg=0.0, snr_db=30.0,
                          time_offsets_s=None, seed=0, span_hz=80.0, eos=True):
    """Detections of every receiver along traj (exact Doppler at each window centre,
    plus the requested impairments), time-ordered by receiver then hop."""
    rng = np.random.default_rng(seed)
    links = make_links(receivers)
    offs = time_offsets_s or {}
    out = []
    for r, l in zip(receivers, links):
        m = int(r.get("num_elements", 1) or 1)
        t = np.arange(window_s / 2 + offs.get(l.name, 0.0), traj.duration_s - window_s / 2, hop_s)
        P, V = traj.position(t), traj.velocity(t)
        f_true = geometry.bistatic_doppler_hz(P, V, l.tx, l.doppler_rx, l.wavelength)
        theta = aoa.true_angle_from_axis_deg(P, l.aoa_rx, l.axis_deg)
        for k in range(len(t)):
            dets = []        # (f, magnitude, snapshot)

            def snap(th, amp):
                if m < 2:
                    return np.ones(1, np.complex64) * amp
                a = geometry.steering_vector(th, m, r["array"]["spacing_m"], l.wavelength)
                noise = (rng.normal(size=m) + 1j * rng.normal(size=m)) * amp * 10 ** (-snr_db / 20) / math.sqrt(2)
                return (amp * a * np.exp(1j * rng.uniform(0, 2 * np.pi)) + noise).astype(np.complex64)
            if rng.uniform() >= p_miss:
                amp = 10.0 * (1 + 0.1 * rng.normal())
                th = float(np.clip(theta[k] + aoa_sigma_deg * rng.normal(), 0.0, 180.0))
                dets.append((f_true[k] + doppler_sigma_hz * rng.normal(), amp, snap(th, amp)))
            if rng.uniform() < p_false:
                amp = 10.0 * rng.uniform(0.5, 1.5)
                dets.append((rng.uniform(-span_hz, span_hz), amp, snap(rng.uniform(0, 180), amp)))
            order = rng.permutation(len(dets))
            dets = [dets[j] for j in order]
            if dets:
                best = max(dets, key=lambda d: d[1])
                base_f, base_m = best[0], best[1]
            else:
                base_f, base_m = rng.uniform(-span_hz, span_hz), 1.0
            out.append(Detections(
                receiver=l.name, time_s=float(t[k]), hop_index=k, valid=True, flags=(),
                doppler_hz=np.array([d[0] for d in dets]), magnitude=np.array([d[1] for d in dets]),
                threshold=np.full(len(dets), 3.0), snr_db=np.full(len(dets), 20.0),
                delay_samples=np.zeros(len(dets), np.int32), baseline_doppler_hz=float(base_f),
                baseline_magnitude=float(base_m),
                snapshots=np.array([d[2] for d in dets], np.complex64).reshape(len(dets), max(m, 1))))
        if eos:
            out.append(Detections(receiver=l.name, time_s=float(t[-1] + hop_s),
                                  hop_index=len(t), valid=False, flags=("eos",),
                                  snapshots=np.zeros((0, max(m, 1)), np.complex64)))
    return out


def position_errors_m(rows, traj):
    """|track - truth| at each row time."""
    if not rows:
        return np.array([np.inf])
    t = np.array([r.time_s for r in rows])
    p = np.array([[r.x_m, r.y_m] for r in rows])
    return np.linalg.norm(p - traj.position(t), axis=1)
