# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene model of the simulator: receivers, illuminators, trajectories, and the
synthesis of every channel of one receiver, chunk after chunk.

Per receiver (all channels share one sample clock and one local oscillator):
  reference     = direct path (delay 0, 0 dB) + small multipath + noise
  surveillance  = element m of a ULA: direct-path leakage (delay 0, the array
                  phase of the base station's direction) + static clutter
                  (fractionally delayed copies with the array phase of their
                  directions) + the drone echo + rotor micro-Doppler + optional
                  movers + noise (independent per element)
and a carrier offset common to every channel of the receiver.

The drone echo has the exact bistatic delay (R_b(t) - L) / c (fractional,
interpolated with a windowed sinc and a first-order correction inside a chunk)
and the exact phase -2 pi (R_b(t) - L) / lambda per sample (R_b evaluated
exactly on a 1 ms grid, linearly interpolated: error < 1e-6 m), so its
Doppler is geometry.bistatic_doppler_hz. Element m adds +2 pi (r_m . u) /
lambda. Its power follows the bistatic radar equation relative to the direct
path:  P_echo / N = DNR_site * sigma * L^2 / (4 pi R_tx^2 R_rx^2).

Unit noise power per channel (E|n|^2 = 1): levels in dB are SNRs.
"""

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.lib.stride_tricks import as_strided
from scipy import special
from scipy.interpolate import CubicSpline

from . import geometry
from .blas import single_threaded_blas
from .lte import LteDownlink

C_MPS = geometry.SPEED_OF_LIGHT_MPS


# --------------------------------------------------------------------------
# trajectories
# --------------------------------------------------------------------------
class Trajectory:
    """Position and velocity (2-D, m and m/s) as functions of time in s (vectorized)."""

    duration_s = math.inf

    def position(self, t):
        raise NotImplementedError

    def velocity(self, t):
        raise NotImplementedError


class WaypointTrajectory(Trajectory):
    """Legs flown at constant speed between waypoints, corners rounded.

    speeds_mps: one speed, or one per leg. turn_s: the time constant of the
    turns (the constant-speed path is smoothed with a Gaussian of that width),
    which rounds corners over about speed * turn_s metres. The path starts and
    ends at full speed. Past its duration the path is flown back (and forth).
    hold_s: optional hover time at each waypoint (one value, or one per waypoint; 0 = fly
    through): the drone stops there, the smoothing turns the stop into a deceleration and
    an acceleration over about turn_s.
    """

    def __init__(self, waypoints_m, speeds_mps=3.0, turn_s=1.0, grid_s=0.01, hold_s=None):
        wp = np.asarray(waypoints_m, float)
        if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
            raise ValueError("waypoints_m must be a list of at least two [x, y] points")
        legs = np.diff(wp, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        if np.any(lengths < 1e-6):
            raise ValueError("waypoints_m has two equal consecutive points")
        speeds = np.broadcast_to(np.asarray(speeds_mps, float), (len(legs),))
        if np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
            raise ValueError(f"speeds_mps must be positive, got {speeds_mps}")
        if not turn_s >= 0:
            raise ValueError(f"turn_s must be >= 0, got {turn_s}")
        self.waypoints_m = wp
        self.speeds_mps = speeds.copy()
        self.turn_s = float(turn_s)
        t_nodes = np.r_[0, np.cumsum(lengths / speeds)]
        self.hold_s = None
        if hold_s is not None:
            hold = np.broadcast_to(np.asarray(hold_s, float), (len(wp),)).copy()
            if np.any(~np.isfinite(hold)) or np.any(hold < 0):
                raise ValueError(f"hold_s must be >= 0, got {hold_s}")
            if np.any(hold > 0):
                self.hold_s = hold
                # each waypoint becomes two nodes (arrival, departure) hold apart
                t_nodes = t_nodes + np.r_[0, np.cumsum(hold[:-1])]
                t_nodes = np.ravel(np.column_stack([t_nodes, t_nodes + hold]))
                wp = np.repeat(wp, 2, axis=0)
        self.duration_s = float(t_nodes[-1])
        pad = 4 * self.turn_s + grid_s
        t = np.arange(-pad, self.duration_s + pad + grid_s / 2, grid_s)
        # piecewise-linear path, extended straight beyond both ends
        p = np.stack([np.interp(t, t_nodes, wp[:, i]) for i in range(2)], axis=-1)
        v0, v1 = legs[0] / lengths[0] * speeds[0], legs[-1] / lengths[-1] * speeds[-1]
        p[t < 0] = wp[0] + t[t < 0, None] * v0
        p[t > self.duration_s] = wp[-1] + (t[t > self.duration_s, None] - self.duration_s) * v1
        if self.turn_s > 0:
            sig = self.turn_s / grid_s
            half = int(4 * sig) + 1
            g = np.exp(-0.5 * (np.arange(-half, half + 1) / sig) ** 2)
            g /= g.sum()
            ps = np.stack([np.convolve(p[:, i], g, mode="same") for i in range(2)], axis=-1)
            ok = slice(half, len(t) - half)
            t, p = t[ok], ps[ok]
        self._spline = CubicSpline(t, p, axis=0)
        self._dspline = self._spline.derivative()

    def _fold(self, t):
        t = np.asarray(t, float)
        T = self.duration_s
        lap = np.floor(t / T)
        tau = t - lap * T
        back = (lap % 2 == 1) & (t > 0)
        return np.where(back, T - tau, np.where(t < 0, t, tau)), np.where(back, -1.0, 1.0)

    def position(self, t):
        tau, _ = self._fold(t)
        return self._spline(tau)

    def velocity(self, t):
        tau, sign = self._fold(t)
        return self._dspline(tau) * np.asarray(sign)[..., None]


class OscillatingTrajectory(Trajectory):
    """Back and forth along a line: centre + direction * amplitude * sin(w t + phase)."""

    def __init__(self, center_m, heading_deg, amplitude_m, peak_speed_mps, phase_rad=0.0):
        if amplitude_m <= 0 or peak_speed_mps <= 0:
            raise ValueError("amplitude_m and peak_speed_mps must be positive")
        self.center_m = np.asarray(center_m, float)
        self.direction = geometry.direction(heading_deg)
        self.amplitude_m = float(amplitude_m)
        self.omega = peak_speed_mps / amplitude_m
        self.phase_rad = float(phase_rad)

    def position(self, t):
        s = self.amplitude_m * np.sin(self.omega * np.asarray(t, float) + self.phase_rad)
        return self.center_m + s[..., None] * self.direction

    def velocity(self, t):
        s = self.amplitude_m * self.omega * np.cos(self.omega * np.asarray(t, float) + self.phase_rad)
        return s[..., None] * self.direction


# --------------------------------------------------------------------------
# scene description
# --------------------------------------------------------------------------
@dataclass
class ReceiverSite:
    name: str
    position_m: tuple
    illuminator_m: tuple
    carrier_hz: float
    num_elements: int = 4
    spacing_m: float = None  # default: half the wavelength
    axis_deg: float = 0.0
    cell_id: int = 142
    cfo_hz: float = None  # receiver LO offset; default drawn from the seed, |f| < 250 Hz
    # per-element complex gain of the surveillance array (an uncalibrated array: the LO phase
    # of each channel, cable and LNA gains); None = ideal. Applied to everything the element
    # receives (leakage, clutter, echoes), not to its thermal noise.
    phase_errors_deg: tuple = None
    gain_errors_db: tuple = None
    # sampling-clock offset of the site (ppm): its samples are taken at fs * (1 + ppm 1e-6)
    # true rate while the recording says fs, so the echo's geometry runs on a time axis that
    # drifts by ppm 1e-6 * t against the other sites and its Doppler is scaled by 1 / (1 + ppm
    # 1e-6). The LO, derived from the same reference, is off by ppm 1e-6 * carrier_hz on top of
    # cfo_hz. None or 0 = off.
    clock_ppm: float = None

    def __post_init__(self):
        self.position_m = np.asarray(self.position_m, float)
        self.illuminator_m = np.asarray(self.illuminator_m, float)
        if self.position_m.shape != (2,) or self.illuminator_m.shape != (2,):
            raise ValueError(f"receiver {self.name}: position_m and illuminator_m must be [x, y]")
        if np.linalg.norm(self.position_m - self.illuminator_m) < 1.0:
            raise ValueError(f"receiver {self.name}: illuminator at the receiver")
        self.wavelength_m = geometry.wavelength_m(self.carrier_hz)
        if int(self.num_elements) < 1:
            raise ValueError(f"receiver {self.name}: num_elements must be >= 1")
        self.num_elements = int(self.num_elements)
        if self.spacing_m is None:
            self.spacing_m = self.wavelength_m / 2
        if not self.spacing_m > 0:
            raise ValueError(f"receiver {self.name}: spacing_m must be positive")
        self.element_gain = None
        if self.phase_errors_deg is not None or self.gain_errors_db is not None:
            ph = self._per_element(self.phase_errors_deg, "phase_errors_deg")
            gd = self._per_element(self.gain_errors_db, "gain_errors_db")
            self.element_gain = 10.0 ** (gd / 20.0) * np.exp(1j * np.radians(ph))
        if self.clock_ppm is not None and not (math.isfinite(self.clock_ppm)
                                               and abs(self.clock_ppm) < 1000):
            raise ValueError(f"receiver {self.name}: clock_ppm must be within +-1000, "
                             f"got {self.clock_ppm}")

    def _per_element(self, v, what):
        if v is None:
            return np.zeros(self.num_elements)
        a = np.asarray(v, float).ravel()
        if a.shape != (self.num_elements,) or not np.all(np.isfinite(a)):
            raise ValueError(f"receiver {self.name}: {what} must be {self.num_elements} finite "
                             f"numbers (one per element), got {v!r}")
        return a

    @property
    def clock_scale(self):
        """True sample rate / nominal sample rate (1 + ppm 1e-6)."""
        return 1.0 + (self.clock_ppm or 0.0) * 1e-6

    @property
    def array_centre_m(self):
        """Centre of the ULA (element 0 at position_m, element m at m * spacing along the axis)."""
        return geometry.array_centre(self.position_m, self.num_elements, self.spacing_m,
                                     self.axis_deg)

    @property
    def baseline_m(self):
        return float(np.linalg.norm(self.position_m - self.illuminator_m))

    def config(self):
        """The receiver configuration dict of the trackers (see scenario.py)."""
        return {"name": self.name, "position_m": [float(v) for v in self.position_m],
                "illuminator_m": [float(v) for v in self.illuminator_m],
                "carrier_hz": float(self.carrier_hz), "num_elements": self.num_elements,
                "array": ({"spacing_m": float(self.spacing_m), "axis_deg": float(self.axis_deg)}
                          if self.num_elements > 1 else None)}


@dataclass
class Mover:
    """A further moving scatterer (a walker, a car): body echo only."""
    name: str
    trajectory: Trajectory
    rcs_m2: float


@dataclass
class Scene:
    """Everything the simulator needs; levels are dB above the noise of one channel.

    reference_dnr_db: direct path in the reference channel.
    leakage_dnr_db: direct path leaking into each surveillance element (None: off).
    site_dnr_db: the direct path that the surveillance beam (aimed at the scene)
        would see at its full gain: the echo's radar equation is scaled from it.
    clutter_paths / clutter_cnr_db / clutter_delay_us: static clutter per receiver,
        drawn from the seed (levels and delays uniform in the given ranges).
    reference_multipath_*: the reference channel's own small multipath.
    rotors: number of rotors (sinusoidal phase modulation, peak +-rotor_peak_doppler_hz,
        rates around rotor_rate_hz, each rotor_level_db below the body echo).
    noise: thermal noise on (unit power per channel) or off (for tests).
    echo_multipath_db: a ground bounce of the drone's echo on its way to each receiver, this
        many dB relative to the echo (reflection coefficient -1 times the level; None: off).
        The scene is 2-D; the bounce's extra path is that of a drone at target_height_m over
        flat ground seen by an antenna at receiver_height_m: sqrt(R^2 + (h_t + h_r)^2) -
        sqrt(R^2 + (h_t - h_r)^2) with R the horizontal range, so its Doppler differs from the
        echo's by a fraction of the receive leg's (about 2 h_t h_r / R^2 of it).
    """
    receivers: list
    target: Trajectory
    duration_s: float = None
    target_rcs_m2: float = 0.01
    movers: list = field(default_factory=list)
    reference_dnr_db: float = 55.0
    leakage_dnr_db: float = 52.0
    site_dnr_db: float = 45.0
    clutter_paths: int = 4
    clutter_cnr_db: tuple = (15.0, 35.0)
    clutter_delay_us: tuple = (0.4, 1.5)
    reference_multipath_paths: int = 2
    reference_multipath_db: tuple = (-35.0, -30.0)
    reference_multipath_delay_us: tuple = (0.4, 1.0)
    rotors: int = 4
    rotor_rate_hz: float = 95.0
    rotor_peak_doppler_hz: float = 800.0
    rotor_level_db: float = -15.0
    noise: bool = True
    name: str = "custom"
    echo_multipath_db: float = None
    target_height_m: float = 20.0
    receiver_height_m: float = 5.0

    def __post_init__(self):
        if self.duration_s is None:
            self.duration_s = self.target.duration_s
        if not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration_s must be positive and finite, got {self.duration_s}")
        if len(self.receivers) < 1:
            raise ValueError("a scene needs at least one receiver")
        if self.echo_multipath_db is not None and not math.isfinite(self.echo_multipath_db):
            raise ValueError(f"echo_multipath_db must be a number, got {self.echo_multipath_db}")
        if not (self.target_height_m > 0 and self.receiver_height_m > 0):
            raise ValueError("target_height_m and receiver_height_m must be positive")

    def truth(self, step_s=0.01):
        """(time_s, x_m, y_m) rows every step_s over the duration."""
        t = np.arange(0, int(math.floor(self.duration_s / step_s + 1e-9)) + 1) * step_s
        p = self.target.position(t)
        return np.column_stack([t, p])

    def receiver_configs(self):
        return [r.config() for r in self.receivers]

    def truth_doppler_hz(self, time_s, step_s=1e-3):
        """{receiver name: bistatic Doppler of the drone's echo (Hz)} at time_s, as the
        simulator applies it: the time derivative of the echo's phase at the array centre
        (the mean phase of the elements, echo_phase_rad), by a central difference over step_s
        on the recording's (the site's own clock's) time axis. The ground bounce
        (echo_multipath_db) is a corruption, not the truth: it is not included."""
        t = np.asarray(time_s, float)
        out = {}
        for rx in self.receivers:
            k = rx.clock_scale
            # recording time tau, true time tau / k: d phase / d tau
            ph = [echo_phase_rad(rx, self.target.position((t + d) / k)) for d in (-step_s, step_s)]
            out[rx.name] = (ph[1] - ph[0]) / (2 * step_s) / (2 * math.pi)
        return out


def echo_excess_m(rx, p):
    """Bistatic excess path R_tx + R_rx - L of a scatterer at p (m), element 0's."""
    return geometry.bistatic_range_m(p, rx.illuminator_m, rx.position_m) - rx.baseline_m


def echo_phase_rad(rx, p):
    """The echo's carrier phase the simulator gives a scatterer at p (one or many [x, y]),
    averaged over the array's elements (= the phase at the array centre): element 0's
    -2 pi excess / lambda plus the mean of element m's m psi (psi = 2 pi d cos(angle from
    the axis) / lambda, the angle seen from the array centre: the least-squares phase slope
    of the exact spherical wavefront over the elements), without the element gain errors."""
    p = np.asarray(p, float)
    phase = -2 * math.pi * echo_excess_m(rx, p) / rx.wavelength_m
    if rx.num_elements > 1:
        u = p - rx.array_centre_m
        cosg = (u @ geometry.direction(rx.axis_deg)) / np.linalg.norm(u, axis=-1)
        phase = phase + 0.5 * (rx.num_elements - 1) * 2 * math.pi * rx.spacing_m / \
            rx.wavelength_m * cosg
    return phase


def ground_bounce_extra_m(rx, p, target_height_m, receiver_height_m):
    """Extra path (m) of the ground-bounced receive leg over the direct one (see Scene)."""
    r2 = np.sum((np.asarray(p, float) - rx.position_m) ** 2, axis=-1)
    return np.sqrt(r2 + (target_height_m + receiver_height_m) ** 2) - \
        np.sqrt(r2 + (target_height_m - receiver_height_m) ** 2)


# --------------------------------------------------------------------------
# presets at the paper's geometry
# --------------------------------------------------------------------------
from .names import PRESETS  # noqa: E402


def preset_trajectory(name):
    # The receivers' arrays lie on the x axis (axis 0 deg): the drone stays at
    # y > 15 m, on one side of that line (no ULA front/back ambiguity), and
    # 20-62 m from both receivers (about 35 m on average), never over them.
    if name == "u-shape":
        return WaypointTrajectory([[-5, 44], [-5, 20], [45, 20], [45, 44]],
                                  [3.0, 3.5, 3.0], turn_s=1.0)
    if name == "triangle":
        return WaypointTrajectory([[-5, 20], [45, 20], [20, 50], [-5, 20]],
                                  [3.5, 3.5, 3.5], turn_s=1.0)
    raise ValueError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")


def preset_receivers(elements=4):
    return [ReceiverSite("rx1", (0.0, 0.0), (-140.0, 145.0), 1.85e9, elements, cell_id=142),
            ReceiverSite("rx2", (40.0, 0.0), (230.0, -100.0), 1.87e9, elements, cell_id=86)]


def preset_movers():
    # off the drone's path: a walker on a path south of the receivers, a car
    # on a road further south-west (both at y < 0, the drone flies at y > 15)
    return [Mover("walker", OscillatingTrajectory((10.0, -25.0), 20.0, 20.0, 1.5), 0.5),
            Mover("car", OscillatingTrajectory((0.0, -70.0), 0.0, 120.0, 10.0, 0.4), 5.0)]


def preset_scene(name="u-shape", elements=4, duration_s=None, extra_movers=False, **kw):
    """The paper's geometry with the named trajectory (see PRESETS)."""
    return Scene(receivers=preset_receivers(elements), target=preset_trajectory(name),
                 duration_s=duration_s, movers=preset_movers() if extra_movers else [],
                 name=name, **kw)


# --------------------------------------------------------------------------
# synthesis
# --------------------------------------------------------------------------
_HALF = 4      # windowed-sinc half width (samples)
_BETA = 5.0    # Kaiser window of the interpolator


def _kernel(u):
    """Kaiser-windowed sinc interpolator, support |u| < _HALF samples."""
    u = np.asarray(u, float)
    w = np.where(np.abs(u) < _HALF,
                 special.i0(_BETA * np.sqrt(np.clip(1 - (u / _HALF) ** 2, 0, 1))) / special.i0(_BETA), 0.0)
    return np.sinc(u) * w


def _dkernel(u, h=1e-4):
    return (_kernel(np.asarray(u) + h) - _kernel(np.asarray(u) - h)) / (2 * h)


def _cis(phase):
    """exp(1j * phase) for float32 phases (cos/sin are much faster than complex exp)."""
    out = np.empty(phase.shape, np.complex64)
    v = out.view(np.float32).reshape(phase.shape + (2,))
    np.cos(phase, out=v[..., 0])
    np.sin(phase, out=v[..., 1])
    return out


def _db(x):
    return 10.0 ** (x / 20.0)


class _NoisePool:
    """Gaussian noise served from a pool at random offsets, chunk by chunk.

    Drawing 5 x 2.5 M normals per second costs more than the rest of the
    simulator; a 2^20-sample pool read at a random offset with a random phase
    per channel and chunk is white, and independent across channels and
    chunks for every correlation the receiver computes (two segments would
    have to start at the same pool offset to the sample). fresh=True draws
    new noise for every sample instead. The pieces sit at fixed absolute sample
    positions and each piece's draw comes from its own seed (seed, channel,
    piece), so the stream does not depend on how GNU Radio splits it into calls.
    """

    SIZE = 1 << 20
    PIECE = 1 << 17

    def __init__(self, seed, fresh=False):
        self.seed, self.fresh = list(seed), fresh
        if not fresh:
            z = np.random.default_rng(self.seed).standard_normal((2, self.SIZE + self.PIECE),
                                                                 dtype=np.float32)
            self.pool = ((z[0] + 1j * z[1]) * np.float32(math.sqrt(0.5))).astype(np.complex64)

        self._pieces = {}   # channel -> (piece index, pool offset or fresh noise, phase)

    def _piece(self, channel, piece):
        """(pool offset or the piece's fresh noise, phase) of one channel's piece."""
        cached = self._pieces.get(channel)
        if cached is None or cached[0] != piece:
            rng = np.random.default_rng(self.seed + [channel, piece])
            if self.fresh:
                z = rng.standard_normal((2, self.PIECE), dtype=np.float32)
                src = (z[0] + 1j * z[1]) * np.float32(math.sqrt(0.5))
                ph = np.complex64(1.0)
            else:
                src = int(rng.integers(0, self.SIZE))
                ph = np.complex64(np.exp(2j * np.pi * rng.random()))
            cached = self._pieces[channel] = (piece, src, ph)
        return cached[1], cached[2]

    def add_to(self, y, n0):
        """Adds the noise of absolute samples n0 .. n0 + n to y (channels x n)."""
        n = y.shape[-1]
        for c, row in enumerate(y.reshape(-1, n)):
            pos = 0
            while pos < n:
                p, a = divmod(n0 + pos, self.PIECE)
                k = min(n - pos, self.PIECE - a)
                src, ph = self._piece(c, p)
                seg = src[a:a + k] if self.fresh else self.pool[src + a:src + a + k]
                row[pos:pos + k] += seg * ph
                pos += k


class ReceiverSynth:
    """All 1 + M channels of one receiver of a scene, generated chunk by chunk.

    generate(n) -> complex64 array (1 + M, n): row 0 the reference, rows 1..M
    the surveillance elements. Memory does not grow with the duration.
    illuminator: "synthetic" (LteDownlink) or "capture:<path>" (lte_capture).
    period_s: None = every sample new; else the illuminator, the static paths (direct path,
    multipath, leakage, clutter) and the noise repeat with this period (rounded up to whole
    chunks) and are computed once; the echoes and the LO offset stay per sample. This costs a
    fifth to a third less CPU (the simulation GUI uses it) and is the same scene to a
    receiver whose canceller and CAF windows are shorter than the period (no window holds a
    sample twice); memory: (2 + M) x 8 bytes x period x fs.
    echo_kernel: "cxx" synthesizes the echoes per sample in C++ (bistatic.echo_synth, without
    the GIL: the sources of a flowgraph then leave the interpreter to the GUI and the tracker);
    "numpy" is its reference implementation (the same samples within float32 rounding).
    """

    CHUNK = 1 << 16

    def __init__(self, scene, receiver_index=0, sample_rate_hz=2.5e6, seed=1,
                 illuminator="synthetic", fresh_noise=False, period_s=None, echo_kernel="cxx"):
        if not (0 <= receiver_index < len(scene.receivers)):
            raise ValueError(f"receiver_index {receiver_index} out of range "
                             f"(scene has {len(scene.receivers)} receivers)")
        if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
        if echo_kernel not in ("cxx", "numpy"):
            raise ValueError(f"echo_kernel must be 'cxx' or 'numpy', got {echo_kernel!r}")
        single_threaded_blas()
        self.scene = scene
        self.rx = rx = scene.receivers[receiver_index]
        self.index = receiver_index
        self.fs = fs = float(sample_rate_hz)
        self.num_channels = 1 + rx.num_elements
        self.total_samples = int(round(scene.duration_s * fs))
        rng = np.random.default_rng([int(seed), receiver_index, 0x5CE])
        self._rng = rng
        if illuminator == "synthetic":
            self.source = LteDownlink(fs, cell_id=rx.cell_id, seed=int(seed) * 7919 + receiver_index)
        elif isinstance(illuminator, str) and illuminator.startswith("capture:"):
            from .lte_capture import CaptureIlluminator
            self.source = CaptureIlluminator(illuminator[len("capture:"):], fs,
                                             start_s=0.37 * receiver_index)
        else:
            raise ValueError(f"illuminator must be 'synthetic' or 'capture:<path>', got {illuminator!r}")
        self.cfo_hz = rx.cfo_hz if rx.cfo_hz is not None else float(rng.uniform(-250, 250))
        if rx.clock_ppm:
            self.cfo_hz += rx.clock_ppm * 1e-6 * rx.carrier_hz
        # the echo's geometry runs on the site's true time: sample n at n / (fs (1 + ppm))
        self._fs_true = fs * rx.clock_scale
        gain = rx.element_gain
        lam = rx.wavelength_m
        M = rx.num_elements
        axis = self._axis = geometry.direction(rx.axis_deg)
        self._psi_scale = 2 * math.pi * rx.spacing_m / lam  # psi = scale * cos(angle from axis)
        m = np.arange(M)

        def element_phases(u):
            return np.exp(1j * self._psi_scale * m * float(np.dot(u, axis)))

        # static paths: (delay in samples, complex gain per output row)
        paths = []
        ref_row = np.zeros(1 + M, complex)
        ref_row[0] = _db(scene.reference_dnr_db)
        paths.append((0.0, ref_row))
        for _ in range(scene.reference_multipath_paths):
            row = np.zeros(1 + M, complex)
            row[0] = _db(scene.reference_dnr_db + rng.uniform(*scene.reference_multipath_db)) * \
                np.exp(2j * np.pi * rng.random())
            paths.append((rng.uniform(*scene.reference_multipath_delay_us) * 1e-6 * fs, row))
        if scene.leakage_dnr_db is not None:
            # the eNB's plane wave seen from the array centre, as the exact wavefront's phase
            # slope over the elements is (the calibrator expects it so; echo_phase_rad)
            u_bs = rx.illuminator_m - rx.array_centre_m
            u_bs = u_bs / np.linalg.norm(u_bs)
            row = np.zeros(1 + M, complex)
            row[1:] = _db(scene.leakage_dnr_db) * np.exp(2j * np.pi * rng.random()) * element_phases(u_bs)
            if gain is not None:
                row[1:] *= gain
            paths.append((0.0, row))
        for _ in range(scene.clutter_paths):
            bearing = rng.uniform(0, 2 * np.pi)
            u = np.array([math.cos(bearing), math.sin(bearing)])
            row = np.zeros(1 + M, complex)
            row[1:] = _db(rng.uniform(*scene.clutter_cnr_db)) * np.exp(2j * np.pi * rng.random()) * \
                element_phases(u)
            if gain is not None:
                row[1:] *= gain
            paths.append((rng.uniform(*scene.clutter_delay_us) * 1e-6 * fs, row))
        # longest echo delay over the scene bounds the filter length
        t_probe = np.linspace(0, scene.duration_s, 2001)
        d_max = max(self._echo_delay_samples(scene.target.position(t_probe)).max(),
                    max(d for d, _ in paths))
        if scene.echo_multipath_db is not None:
            d_max = max(d_max, self._echo_delay_samples(scene.target.position(t_probe), True).max())
        for mv in scene.movers:
            d_max = max(d_max, self._echo_delay_samples(mv.trajectory.position(t_probe)).max())
        self.num_taps = L = int(math.ceil(2 * _HALF + d_max)) + 2
        j = np.arange(L)
        static = np.zeros((L, 1 + M), complex)
        for d, row in paths:
            static += _kernel(j - _HALF - d)[:, None] * row[None, :]
        # the LO offset multiplies every output: rotate the input and modulate the taps
        self._rot_taps = np.exp(2j * np.pi * self.cfo_hz * j / fs)
        self._static = static * self._rot_taps[:, None]
        self._j = j
        self._kernel = None
        if echo_kernel == "cxx":
            from .bistatic_python import echo_synth
            self._kernel = echo_synth(L, M, self._fs_true)
        self._hist = np.zeros(L - 1, np.complex64)
        self._n0 = 0
        self._arange = np.arange(self.CHUNK, dtype=float)
        self._cfo_step = np.exp(2j * np.pi * self.cfo_hz * np.arange(self.CHUNK) / fs).astype(np.complex64)
        self._noise = _NoisePool([int(seed), receiver_index, 0x401],
                                 fresh_noise) if scene.noise else None
        # rotors: rates spread around rotor_rate_hz, random phases
        nr = scene.rotors
        self._rotor_rate = scene.rotor_rate_hz * (1 + 0.08 * (np.arange(nr) - (nr - 1) / 2)) if nr else np.zeros(0)
        self._rotor_beta = scene.rotor_peak_doppler_hz / np.maximum(self._rotor_rate, 1e-9)
        self._rotor_phase = rng.uniform(0, 2 * np.pi, nr)
        self._rotor_amp = _db(scene.rotor_level_db)
        self._rotor_decim = max(1, int(round(fs / 100e3)))
        self._period = None
        if period_s is not None:
            if not (np.isfinite(period_s) and period_s > 0):
                raise ValueError(f"period_s must be positive, got {period_s}")
            self._make_period(int(math.ceil(period_s * fs / self.CHUNK)) * self.CHUNK)

    def _make_period(self, P):
        """One period of the illuminator and of every channel's static paths plus noise,
        before the LO offset (the static output is the LO phasor times h * x)."""
        L = self.num_taps
        x = self.source.generate(P).astype(np.complex64)
        static = np.ascontiguousarray(self._static / self._rot_taps[:, None])
        y = np.empty((self.num_channels, P), np.complex64)
        for a in range(0, P, self.CHUNK):        # circular: the period's end precedes its start
            seg = x[a - (L - 1):a + self.CHUNK] if a else np.concatenate([x[P - (L - 1):],
                                                                          x[:self.CHUNK]])
            y[:, a:a + self.CHUNK] = self._filter(seg, static)
        if self._noise is not None:
            self._noise.add_to(y, 0)
        self._period = (x, y)

    # -- geometry helpers ----------------------------------------------------
    def _bistatic_excess_m(self, p, bounce=False):
        ex = echo_excess_m(self.rx, p)
        if bounce:
            sc = self.scene
            ex = ex + ground_bounce_extra_m(self.rx, p, sc.target_height_m, sc.receiver_height_m)
        return ex

    def _echo_delay_samples(self, p, bounce=False):
        return self._bistatic_excess_m(p, bounce) / C_MPS * self._fs_true

    def _echo_amplitude(self, p, rcs):
        rt = np.linalg.norm(p - self.rx.illuminator_m)
        rr = np.linalg.norm(p - self.rx.position_m)
        ratio = rcs * self.rx.baseline_m ** 2 / (4 * math.pi * rt ** 2 * rr ** 2)
        return math.sqrt(10 ** (self.scene.site_dnr_db / 10) * ratio)

    def echo_snr_db(self, t=0.0):
        """Per-sample SNR of the drone body echo at time t (dB)."""
        p = self.scene.target.position(float(t))
        return 20 * math.log10(self._echo_amplitude(p, self.scene.target_rcs_m2))

    # -- synthesis -----------------------------------------------------------
    def _echo_taps(self, traj, n0, n, fine, bounce=False):
        """Interpolator taps of a scatterer's echo for this chunk (delay at mid-chunk)."""
        tm = (n0 + n / 2) / self._fs_true
        dc = float(self._echo_delay_samples(traj.position(tm), bounce))
        u = self._j - _HALF - dc
        cols = [_kernel(u)] + ([-_dkernel(u)] if fine else [])
        return np.stack(cols, axis=1) * self._rot_taps[:, None], dc

    def _echo_grids(self, traj, rcs, n0, n, dc, rotors, bounce):
        """The coarse grids of one scatterer's echo over samples n0..n0+n-1 (what the
        per-sample synthesis interpolates): geometry every 1 ms, rotors every R samples."""
        rx, fs = self.rx, self._fs_true
        lam = rx.wavelength_m
        t0, t1 = n0 / fs, (n0 + n) / fs
        # exact geometry on a 1 ms grid, linearly interpolated per sample
        tg = np.arange(math.floor(t0 * 1e3) - 1, math.ceil(t1 * 1e3) + 2) * 1e-3
        pg = traj.position(tg)
        exg = self._bistatic_excess_m(pg, bounce)
        tm = (t0 + t1) / 2
        ex_m = float(np.interp(tm, tg, exg))
        # phase -2 pi excess / lambda: a float64 constant (in c0) plus a small rest per sample
        relg = (exg - ex_m) * (-2 * math.pi / lam)
        dd = (np.float32(-lam / (2 * math.pi) * fs / C_MPS), np.float32(ex_m / C_MPS * fs - dc))
        amp = self._echo_amplitude(traj.position(tm), rcs)
        if bounce:
            amp = -amp * _db(self.scene.echo_multipath_db)
        c0 = np.complex64(amp * np.exp(-2j * math.pi * (ex_m / lam % 1.0)))
        rot = None
        if rotors and len(self._rotor_rate):
            R = self._rotor_decim
            k0 = n0 // R
            kc = np.arange(k0, (n0 + n) // R + 2)
            tc = kc * R / fs
            g = np.ones(len(kc), complex)
            for f_r, beta, ph in zip(self._rotor_rate, self._rotor_beta, self._rotor_phase):
                g += self._rotor_amp * np.exp(1j * beta * np.sin(2 * math.pi * f_r * tc + ph))
            rot = (tc, g)
        cosg = None
        if rx.num_elements > 1:
            ug = pg - rx.array_centre_m
            cosg = (ug @ self._axis) / np.linalg.norm(ug, axis=-1)
        return t0, tg, relg, cosg, dd, c0, rot

    def _echo(self, x_rot, taps, traj, rcs, n0, n, dc, rotors, out, bounce=False):
        """Add one scatterer's echo for samples n0..n0+n-1 to out (M, n) with the C++ kernel
        (without the GIL); bounce: its ground bounce instead (Scene.echo_multipath_db)."""
        t0, tg, relg, cosg, dd, c0, rot = self._echo_grids(traj, rcs, n0, n, dc, rotors, bounce)
        g = self.rx.element_gain
        self._kernel.add(x_rot, np.ascontiguousarray(taps[:, 0], np.complex64),
                         np.ascontiguousarray(taps[:, 1], np.complex64)
                         if taps.shape[1] > 1 else None,
                         t0, tg, relg, cosg, float(dd[0]), float(dd[1]), complex(c0),
                         None if rot is None else rot[0], None if rot is None else rot[1],
                         self._psi_scale, None if g is None else g.astype(np.complex64), out)

    def _echo_numpy(self, base, traj, rcs, n0, n, dc, rotors, out, bounce=False):
        """The numpy reference of _echo (qa_scene compares them); base: the interpolator's
        output columns (the delayed input and its derivative)."""
        rx, fs = self.rx, self._fs_true
        M = rx.num_elements
        t0, tg, relg, cosg, dd, c0, rot = self._echo_grids(traj, rcs, n0, n, dc, rotors, bounce)
        ts = self._arange[:n] * (1.0 / fs) + t0
        rel = np.interp(ts, tg, relg).astype(np.float32)
        s = base[0]
        if len(base) > 1:  # first-order delay correction inside the chunk
            s = s + (rel * dd[0] + dd[1]) * base[1]
        s = s * _cis(rel) * c0
        if rot is not None:
            s *= np.interp(ts, rot[0], rot[1]).astype(np.complex64)
        g = rx.element_gain
        out[0] += s if g is None else s * np.complex64(g[0])
        if M > 1:
            w = _cis((np.interp(ts, tg, cosg) * self._psi_scale).astype(np.float32))
            for mm in range(1, M):
                s = s * w
                out[mm] += s if g is None else s * np.complex64(g[mm])

    def _filter(self, x_rot, taps):
        """Columns of taps applied to the rotated input: (ncols, n)."""
        L = self.num_taps
        n = len(x_rot) - (L - 1)
        # a contiguous copy lets the product go to BLAS (a strided view would not)
        view = np.ascontiguousarray(as_strided(x_rot, (L, n), (x_rot.itemsize, x_rot.itemsize),
                                               writeable=False))
        # view[j, i] = x[i + j]; output i uses x[i + L - 1 - j] * taps[j]
        return np.ascontiguousarray(taps[::-1].T, np.complex64) @ view

    def generate(self, n):
        """The next n samples of every channel: complex64 (1 + M, n)."""
        n = int(n)
        if n <= self.CHUNK:
            return self._chunk(n)
        out = np.empty((self.num_channels, n), np.complex64)
        pos = 0
        while pos < n:
            k = min(n - pos, self.CHUNK)
            out[:, pos:pos + k] = self._chunk(k)
            pos += k
        return out

    def _chunk(self, n):
        n0, C = self._n0, self.num_channels
        if self._period is None:
            x = self.source.generate(n)
        else:
            xp, yp = self._period
            a = n0 % xp.shape[0]
            if a + n > xp.shape[0]:      # only after calls of other sizes than CHUNK
                xp, yp, a = np.roll(xp, -a), np.roll(yp, -a, axis=1), 0
            x = xp[a:a + n]
        rot = self._cfo_step[:n] * np.complex64(np.exp(2j * np.pi * ((self.cfo_hz * n0 / self.fs) % 1.0)))
        x_rot = np.concatenate([self._hist, x * rot])
        sc = self.scene
        scatterers = [(sc.target, sc.target_rcs_m2, True, False)]
        if sc.echo_multipath_db is not None:
            scatterers.append((sc.target, sc.target_rcs_m2, True, True))
        scatterers += [(m.trajectory, m.rcs_m2, False, False) for m in sc.movers]
        cols, spans, echo_taps = ([self._static], [], []) if self._period is None else ([], [], [])
        pos = C if self._period is None else 0
        for traj, _, fine, bounce in scatterers:
            taps, dc = self._echo_taps(traj, n0, n, fine, bounce)
            echo_taps.append((taps, dc))
            if self._kernel is None:     # the numpy reference filters the echoes here too
                cols.append(taps)
                spans.append(slice(pos, pos + taps.shape[1]))
                pos += taps.shape[1]
        # one product for all paths
        y_all = self._filter(x_rot, np.concatenate(cols, axis=1)) if cols else None
        y = y_all[:C] if self._period is None else yp[:, a:a + n] * rot
        for k, ((traj, rcs, fine, bounce), (taps, dc)) in enumerate(zip(scatterers, echo_taps)):
            if self._kernel is None:
                self._echo_numpy(y_all[spans[k]], traj, rcs, n0, n, dc, fine, y[1:], bounce)
            else:
                self._echo(x_rot, taps, traj, rcs, n0, n, dc, fine, y[1:], bounce)
        if self._noise is not None and self._period is None:
            self._noise.add_to(y, self._n0)
        self._hist = x_rot[len(x_rot) - (self.num_taps - 1):]
        self._n0 += n
        return y
