#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Recordings made without the module: a second world, written from the physics with numpy,
scipy and the sigmf package only (nothing of gnuradio.bistatic is imported), that follows the
SigMF and scenario contracts (docs/simulator.md) as an outside recorder would, so that the
module's figures can be checked on signals its own simulator (scene.py) did not make.

    /usr/bin/python3 tests/bench/independent_recordings.py --out DIR [--shape s-curve]
        [--duration-s 16] [--elements 1] [--phase-errors-deg 0] [--illuminator ofdm|PATH]
        [--datatype cf32_le|ci16_le] [--seed 1]

It differs from scene.py on purpose wherever the world allows a choice:
- the illuminator: plain OFDM (15 kHz subcarriers on a 128-point FFT at 1.92 MS/s, cyclic
  prefix 9 samples, QPSK on 108 subcarriers, each 12-subcarrier block occupied with
  probability 0.3-1 per symbol; no synchronisation or reference signals), or a raw RTL-SDR
  capture read here (128-byte header, uint8 IQ) with its DC removed and nothing else (its
  carrier offset stays: every channel of the site sees the same waveform);
- paths: exact per-element path lengths (no plane-wave model), evaluated per sample from an
  analytic trajectory (no spline), delays by cubic Lagrange interpolation (not a windowed
  sinc), the phase -2 pi fc (path - baseline) / c per sample;
- the world: 3-6 static scatterers at random places 60-400 m away (clutter, 15-35 dB over the
  noise at the surveillance channels), the direct path 50 dB over the noise in the reference
  and 45 dB in the surveillance channels, the drone's echo from the bistatic radar equation
  (about -15 dB per sample at 50 m / 200 m for 0.01 m^2), a receiver LO offset (|f| < 300 Hz),
  per-element complex gains (phase errors uniform in +-phase_errors_deg, gain errors up to 1.5
  dB) on everything an element receives, fresh complex Gaussian noise of unit power;
- the flight: an S-curve (one sine period across the box at constant ground speed), a
  figure-eight (lemniscate of Gerono), or a racetrack with a hover, all analytic.

Truth: truth.csv every 10 ms: the position, and per receiver the time derivative of the echo
phase this script applies, averaged over the elements (-(1/lambda) d/dt of the mean bistatic
path; analytic velocity, exact path lengths). scenario.yml: receivers (name, recording,
position_m of element 0, illuminator_m, array {num_elements, spacing_m, axis_deg}), the
target's initial_position_m. The SigMF metadata carries what the contract asks for
(core:datatype, core:sample_rate, core:num_channels, captures[0] core:frequency) and nothing of
our writer's (no annotations)."""

import argparse
import json
import math
import os
import sys

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(HERE, "..", "..", "..", "shared"))
C_MPS = 299_792_458.0
FS_HZ = 1.92e6
NFFT, CP = 128, 9
CHUNK = 1 << 16


# --------------------------------------------------------------------------------------
# flights (analytic position and velocity)
# --------------------------------------------------------------------------------------
def flight(shape, duration_s, rng, centre):
    """(position(t), velocity(t)) for t arrays; centre: the box's centre (m)."""
    cx, cy = centre
    if shape == "s-curve":
        length = rng.uniform(36, 44)
        amp = rng.uniform(5, 9)
        ang = rng.uniform(-0.4, 0.4)
        u, n = np.array([math.cos(ang), math.sin(ang)]), np.array([-math.sin(ang), math.cos(ang)])
        w = 2 * math.pi / duration_s

        def pos(t):
            s = length * (t / duration_s - 0.5)
            return np.outer(s, u) + np.outer(amp * np.sin(w * t), n) + [cx, cy]

        def vel(t):
            return (np.outer(np.full_like(t, length / duration_s), u)
                    + np.outer(amp * w * np.cos(w * t), n))
        return pos, vel
    if shape == "figure-eight":
        a, b = rng.uniform(12, 18), rng.uniform(8, 12)
        ang = rng.uniform(0, math.pi)
        R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        w = 2 * math.pi / (duration_s / 2)   # two laps

        def pos(t):
            return np.stack([a * np.sin(w * t), b * np.sin(w * t) * np.cos(w * t)], 1) @ R.T \
                + [cx, cy]

        def vel(t):
            return np.stack([a * w * np.cos(w * t), b * w * np.cos(2 * w * t)], 1) @ R.T
        return pos, vel
    if shape == "racetrack":
        # two 30 m legs joined by half circles of radius 8 m, flown at 4 m/s, with a stop at
        # the end of the first leg: 3 m/s^2 down, a 3 s hover, 3 m/s^2 up again
        v, a, hover, r, leg = 4.0, 3.0, 3.0, 8.0, 30.0
        length = 2 * leg + 2 * math.pi * r
        t_ramp, d_ramp = v / a, v * v / (2 * a)
        t1 = (leg - d_ramp) / v
        t_hover_end = t1 + t_ramp + hover
        period = t_hover_end + t_ramp + (length - leg - d_ramp) / v

        def arc(t):
            """Path length flown and the speed at t."""
            t = np.mod(t, period)
            tau = t - t1
            s = np.select([t < t1, t < t1 + t_ramp, t < t_hover_end, t < t_hover_end + t_ramp],
                          [v * t, leg - d_ramp + v * tau - a * tau ** 2 / 2, np.full_like(t, leg),
                           leg + a * (t - t_hover_end) ** 2 / 2],
                          leg + d_ramp + v * (t - t_hover_end - t_ramp))
            speed = np.select([t < t1, t < t1 + t_ramp, t < t_hover_end,
                               t < t_hover_end + t_ramp],
                              [np.full_like(t, v), v - a * tau, np.zeros_like(t),
                               a * (t - t_hover_end)], v)
            return np.mod(s, length), speed

        def on_path(s):
            """Position and unit tangent at path length s."""
            b1, b2, b3 = leg, leg + math.pi * r, 2 * leg + math.pi * r
            a1 = -math.pi / 2 + (s - b1) / r
            a2 = math.pi / 2 + (s - b3) / r
            x = np.select([s < b1, s < b2, s < b3], [-leg / 2 + s, leg / 2 + r * np.cos(a1),
                                                      leg / 2 - (s - b2)],
                          -leg / 2 + r * np.cos(a2))
            y = np.select([s < b1, s < b2, s < b3], [np.full_like(s, -r), r * np.sin(a1),
                                                      np.full_like(s, r)], r * np.sin(a2))
            tx_ = np.select([s < b1, s < b2, s < b3], [np.ones_like(s), -np.sin(a1),
                                                        -np.ones_like(s)], -np.sin(a2))
            ty_ = np.select([s < b1, s < b2, s < b3], [np.zeros_like(s), np.cos(a1),
                                                        np.zeros_like(s)], np.cos(a2))
            return np.stack([x, y], 1), np.stack([tx_, ty_], 1)

        def pos(t):
            return on_path(arc(np.asarray(t, float))[0])[0] + [cx, cy]

        def vel(t):
            s_, speed = arc(np.asarray(t, float))
            return on_path(s_)[1] * speed[:, None]
        return pos, vel
    raise SystemExit(f"independent_recordings: unknown shape {shape!r}")


# --------------------------------------------------------------------------------------
# illuminators
# --------------------------------------------------------------------------------------
class Ofdm:
    def __init__(self, rng):
        self.rng = rng
        self.buf = np.zeros(0, complex)
        k = np.r_[1:55, NFFT - 54:NFFT]     # 108 subcarriers around a null DC
        self.bins = k

    def take(self, n):
        while self.buf.size < n:
            syms = []
            for _ in range(140):
                X = np.zeros(NFFT, complex)
                occ = self.rng.uniform(0.3, 1.0)
                q = (self.rng.integers(0, 2, self.bins.size) * 2 - 1
                     + 1j * (self.rng.integers(0, 2, self.bins.size) * 2 - 1)) / math.sqrt(2)
                mask = np.repeat(self.rng.random(self.bins.size // 12) < occ, 12)
                X[self.bins] = q * mask
                x = np.fft.ifft(X) * math.sqrt(NFFT / max(1, mask.sum()))
                syms.append(np.r_[x[-CP:], x])
            self.buf = np.r_[self.buf, np.concatenate(syms)]
        out, self.buf = self.buf[:n], self.buf[n:]
        return out


class Capture:
    """A raw RTL-SDR capture looped (128-byte header, uint8 IQ), its DC removed."""

    def __init__(self, path, start_s):
        raw = np.fromfile(path, np.uint8, offset=128).astype(np.float32)
        x = (raw[0::2] - 127.5) + 1j * (raw[1::2] - 127.5)
        x = x - x.mean()
        self.x = (x / np.sqrt(np.mean(np.abs(x) ** 2))).astype(np.complex128)
        self.i = int(start_s * FS_HZ) % self.x.size

    def take(self, n):
        idx = (self.i + np.arange(n)) % self.x.size
        self.i = (self.i + n) % self.x.size
        return self.x[idx]


# --------------------------------------------------------------------------------------
# one receiver's recording
# --------------------------------------------------------------------------------------
H = 16   # samples of history kept before each chunk (delays up to H - 2 samples)


def lagrange_delay(x, d):
    """x evaluated at n - d[n] (0 <= d < H - 2 samples): cubic Lagrange. x has H samples of
    history before the output's first sample."""
    n = np.arange(d.size) + H - d
    k = np.floor(n).astype(int)
    mu = n - k
    xm1, x0, x1, x2 = x[k - 1], x[k], x[k + 1], x[k + 2]
    return (-mu * (mu - 1) * (mu - 2) / 6 * xm1 + (mu + 1) * (mu - 1) * (mu - 2) / 2 * x0
            - (mu + 1) * mu * (mu - 2) / 2 * x1 + (mu + 1) * mu * (mu - 1) / 6 * x2)


def write_receiver(path_base, site, pos, vel, duration_s, illum, rng, datatype, rcs_m2):
    import sigmf
    M = site["M"]
    lam = C_MPS / site["carrier_hz"]
    tx = np.asarray(site["tx"], float)
    elems = np.asarray(site["rx"], float) + np.outer(np.arange(M) * site["spacing_m"],
                                                     [math.cos(math.radians(site["axis_deg"])),
                                                      math.sin(math.radians(site["axis_deg"]))])
    ref_pos = np.asarray(site["rx"], float)
    L = np.linalg.norm(tx - ref_pos)           # the reference antenna's direct path
    gains = site["gains"]
    cfo = site["cfo_hz"]
    clutter = site["clutter"]
    n_total = int(round(duration_s * FS_HZ))
    # the static paths of each element (direct-path leakage 45 dB over the noise, clutter) as
    # one FIR: the Lagrange delays' impulse responses, each with its amplitude and phase
    static = []
    for e in elems:
        h = np.zeros(H, complex)
        imp = np.zeros(2 * H + 3, complex)
        imp[H] = 1.0
        paths = [(np.linalg.norm(tx - e) - L, 45.0)] + \
            [(np.linalg.norm(cpos - tx) + np.linalg.norm(cpos - e) - L, cdb)
             for cpos, cdb in clutter]
        for d_m, db in paths:
            h += math.sqrt(10 ** (db / 10)) * np.exp(-2j * math.pi * d_m / lam) \
                * lagrange_delay(imp, np.full(H, d_m / C_MPS * FS_HZ))
        static.append(h)
    hist = np.zeros(H, complex)
    data = open(path_base + ".sigmf-data", "wb")
    n0 = 0
    try:
        while n0 < n_total:
            n = min(CHUNK, n_total - n0)
            s = illum.take(n + 3)               # 3 samples beyond for the interpolation
            x = np.r_[hist, s]
            t = (n0 + np.arange(n)) / FS_HZ
            lo = np.exp(2j * math.pi * cfo * t)
            ref = math.sqrt(10 ** 5.0) * x[H:H + n]    # direct path, 50 dB over the noise
            out = np.empty((n, 1 + M), np.complex64)
            out[:, 0] = (ref + _noise(rng, n)) * lo
            p = pos(t)
            for m in range(M):
                e = elems[m]
                acc = np.convolve(x, static[m])[H:H + n]
                rt = np.linalg.norm(p - tx, axis=1)
                rr = np.linalg.norm(p - e, axis=1)
                path = rt + rr - L
                # bistatic radar equation, scaled so that 50 m / 200 m and 0.01 m^2 give -15 dB
                amp = np.sqrt(10 ** -1.5 * (rcs_m2 / 0.01) * (50.0 * 200.0) ** 2
                              / (rr * rt) ** 2)
                acc += amp * lagrange_delay(x, path / C_MPS * FS_HZ) \
                    * np.exp(-2j * math.pi * path / lam)
                out[:, 1 + m] = (gains[m] * acc + _noise(rng, n)) * lo
            hist = x[n:n + H]
            # illum gave n + 3: put the 3 look-ahead samples back in front of the next chunk
            illum_back = x[H + n:H + n + 3]
            if hasattr(illum, "buf"):
                illum.buf = np.r_[illum_back, illum.buf]
            else:
                illum.i = (illum.i - 3) % illum.x.size
            if datatype == "ci16_le":
                scale = 2 ** -12   # noise 8 LSB rms, the reference's 50 dB ~2500 rms
                iq = np.empty((n, 2 * (1 + M)), np.int16)
                iq[:, 0::2] = np.clip(np.round(out.real * 32768 * scale), -32768, 32767)
                iq[:, 1::2] = np.clip(np.round(out.imag * 32768 * scale), -32768, 32767)
                data.write(iq.tobytes())
            else:
                data.write(out.tobytes())
            n0 += n
    finally:
        data.close()
    meta = sigmf.SigMFFile(data_file=path_base + ".sigmf-data", global_info={
        sigmf.SigMFFile.DATATYPE_KEY: datatype,
        sigmf.SigMFFile.SAMPLE_RATE_KEY: FS_HZ,
        sigmf.SigMFFile.NUM_CHANNELS_KEY: 1 + M,
        sigmf.SigMFFile.DESCRIPTION_KEY: "independent_recordings.py: channel 0 reference, "
                                         "1.. surveillance elements",
    })
    meta.add_capture(0, metadata={sigmf.SigMFFile.FREQUENCY_KEY: site["carrier_hz"]})
    meta.tofile(path_base + ".sigmf-meta")


def _noise(rng, n):
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2)


def truth_doppler_hz(site, pos, vel, t):
    """Per sample of t: -(1/lambda) d/dt of the echo's path, averaged over the elements."""
    lam = C_MPS / site["carrier_hz"]
    tx = np.asarray(site["tx"], float)
    p, v = pos(t), vel(t)
    u_t = (p - tx) / np.linalg.norm(p - tx, axis=1, keepdims=True)
    rate = np.sum(u_t * v, axis=1)
    M = site["M"]
    acc = np.zeros(t.size)
    for m in range(M):
        e = np.asarray(site["rx"], float) + m * site["spacing_m"] * np.array(
            [math.cos(math.radians(site["axis_deg"])), math.sin(math.radians(site["axis_deg"]))])
        u_r = (p - e) / np.linalg.norm(p - e, axis=1, keepdims=True)
        acc += np.sum(u_r * v, axis=1)
    return -(rate + acc / M) / lam


def make(out, shape, duration_s, M, phase_errors_deg, illuminator, datatype, seed):
    rng = np.random.default_rng(seed)
    os.makedirs(out, exist_ok=True)
    # paper-like: two receivers 35-50 m apart, eNBs 150-300 m away behind them, the flight
    # 30-45 m in front; redrawn until every element sees the whole flight 20-160 deg off axis
    for _ in range(1000):
        base = rng.uniform(35, 50)
        rxs = [np.array([0.0, 0.0]), np.array([base, rng.uniform(-5, 5)])]
        centre = (base / 2 + rng.uniform(-5, 5), rng.uniform(30, 45))
        pos, vel = flight(shape, duration_s, rng, centre)
        t = np.arange(0, duration_s, 0.01)
        pts = pos(t)
        sites = []
        for k, r in enumerate(rxs):
            a = math.radians(rng.uniform(180, 360))     # eNB behind the receivers' line
            tx = r + rng.uniform(150, 300) * np.array([math.cos(a), math.sin(a)])
            axis = rng.uniform(-20, 20) + (0 if k == 0 else 180)
            fc = [1.86e9, 1.8425e9][k]
            sites.append(dict(name=f"rx{k + 1}", rx=r, tx=tx, carrier_hz=fc, M=M,
                              spacing_m=C_MPS / fc / 2, axis_deg=axis,
                              cfo_hz=rng.uniform(-300, 300)))
        ok = all(np.min(np.linalg.norm(pts - s["rx"], axis=1)) > 15 for s in sites)
        if M > 1:
            for s in sites:
                d = pts - s["rx"]
                ang = (np.degrees(np.arctan2(d[:, 1], d[:, 0])) - s["axis_deg"]) % 360
                ok = ok and bool(np.all((ang > 20) & (ang < 160))
                                 or np.all((ang > 200) & (ang < 340)))
        if ok:
            break
    else:
        raise SystemExit("independent_recordings: no geometry met the constraints")
    rcs = 10 ** (rng.uniform(-10, 0) / 10)
    for k, s in enumerate(sites):
        ph = np.radians(rng.uniform(-phase_errors_deg, phase_errors_deg, M)) if M > 1 \
            else np.zeros(1)
        ph[0] = 0.0 if M > 1 else ph[0]
        g = 10 ** (rng.uniform(-1.5, 1.5, M) / 20) if phase_errors_deg > 0 else np.ones(M)
        s["gains"] = g * np.exp(1j * ph)
        s["clutter"] = []
        for _ in range(rng.integers(3, 7)):
            a = rng.uniform(0, 2 * math.pi)
            s["clutter"].append((s["rx"] + rng.uniform(60, 400) * np.array([math.cos(a),
                                                                             math.sin(a)]),
                                 rng.uniform(15, 35)))
        if illuminator == "ofdm":
            illum = Ofdm(np.random.default_rng(seed * 100 + k))
        else:
            illum = Capture(illuminator, 0.37 * k)
        write_receiver(os.path.join(out, s["name"]), s, pos, vel, duration_s, illum,
                       np.random.default_rng(seed * 1000 + k), datatype, rcs)
        print(f"independent_recordings: {s['name']} written", file=sys.stderr)
    t = np.round(np.arange(0, duration_s + 1e-9, 0.01), 2)
    p = pos(t)
    cols = [truth_doppler_hz(s, pos, vel, t) for s in sites]
    with open(os.path.join(out, "truth.csv"), "w") as f:
        f.write("time_s,x_m,y_m," + ",".join(f"doppler_{s['name']}_hz" for s in sites) + "\n")
        for i in range(t.size):
            f.write(f"{t[i]:.2f},{p[i, 0]:.4f},{p[i, 1]:.4f},"
                    + ",".join(f"{c[i]:.4f}" for c in cols) + "\n")
    scen = {"receivers": [], "target": {"initial_position_m": [float(x) for x in p[0]]}}
    for s in sites:
        r = {"name": s["name"], "recording": s["name"] + ".sigmf-meta",
             "position_m": [float(x) for x in s["rx"]],
             "illuminator_m": [float(x) for x in s["tx"]]}
        if M > 1:
            r["array"] = {"num_elements": M, "spacing_m": float(s["spacing_m"]),
                          "axis_deg": float(s["axis_deg"])}
        scen["receivers"].append(r)
    with open(os.path.join(out, "scenario.yml"), "w") as f:
        yaml.safe_dump(scen, f, sort_keys=False)
    info = dict(shape=shape, duration_s=duration_s, elements=M, seed=seed,
                phase_errors_deg=phase_errors_deg, illuminator=illuminator, datatype=datatype,
                rcs_dbsm=round(10 * math.log10(rcs), 1),
                phase_deg={s["name"]: [round(float(x), 1) for x in np.degrees(np.angle(s["gains"]))]
                           for s in sites})
    with open(os.path.join(out, "independent.json"), "w") as f:
        json.dump(info, f, indent=1)
    return os.path.join(out, "scenario.yml")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--shape", default="s-curve", choices=("s-curve", "figure-eight",
                                                            "racetrack"))
    ap.add_argument("--duration-s", type=float, default=16.0)
    ap.add_argument("--elements", type=int, default=1)
    ap.add_argument("--phase-errors-deg", type=float, default=0.0)
    ap.add_argument("--illuminator", default="ofdm", help="ofdm or a capture's path")
    ap.add_argument("--datatype", default="cf32_le", choices=("cf32_le", "ci16_le"))
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    print(make(a.out, a.shape, a.duration_s, a.elements, a.phase_errors_deg, a.illuminator,
               a.datatype, a.seed))


if __name__ == "__main__":
    main(sys.argv[1:])
