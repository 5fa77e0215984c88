#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene model and echo synthesis: known answers from the geometry module."""

import math
import os

import numpy as np
from gnuradio import gr_unittest

from gnuradio.bistatic import geometry, scene
from gnuradio.bistatic.testing import main, needs_shared_data, shared_data_dir

FS = 2.5e6


def echo_only(name="u-shape", **kw):
    """Noise-free scene with the drone body echo as the only surveillance signal."""
    args = dict(noise=False, leakage_dnr_db=None, clutter_paths=0, reference_multipath_paths=0,
                rotors=0, duration_s=1.6)
    args.update(kw)
    return scene.preset_scene(name, **args)


def element_phase_slopes(y, rx, source_m, lam):
    """(measured, exact) least-squares phase slope (rad per element) over the elements of an
    array along +x with element 0 at the origin: measured, each element's phase against
    element 0's in the simulated output y; exact, -2 pi (|s - e_m| - |s - e_0|) / lambda of
    the exact path lengths from a source at source_m."""
    m = np.arange(rx.num_elements)
    measured = np.unwrap([np.angle(np.vdot(y[1], y[1 + k])) for k in m])
    e = m[:, None] * rx.spacing_m * np.array([1.0, 0.0])
    s = np.asarray(source_m, float)
    exact = -2 * np.pi * (np.linalg.norm(s - e, axis=1) - np.linalg.norm(s)) / lam
    return np.polyfit(m, measured, 1)[0], np.polyfit(m, exact, 1)[0]


def block_phase(y, blk):
    """Unwrapped phase of surv * conj(ref) summed over blocks, and block centre times."""
    p = y[1] * np.conj(y[0])
    nb = len(p) // blk
    pb = p[: nb * blk].reshape(nb, blk).sum(axis=1)
    return np.unwrap(np.angle(pb)), (np.arange(nb) + 0.5) * blk / FS, pb


class qa_scene(gr_unittest.TestCase):

    def test_echo_doppler_matches_geometry(self):
        for name, rx_index in (("u-shape", 0), ("triangle", 1)):
            sc = echo_only(name)
            syn = scene.ReceiverSynth(sc, rx_index, FS, seed=5)
            y = syn.generate(int(sc.duration_s * FS))
            _, tb, pb = block_phase(y, 2500)  # 1 ms blocks
            rx = sc.receivers[rx_index]
            errs = []
            for c in range(150, len(tb) - 150, 100):
                sl = slice(c - 150, c + 150)
                f_true = geometry.bistatic_doppler_hz(sc.target.position(tb[c]), sc.target.velocity(tb[c]),
                                                      rx.illuminator_m, rx.position_m, rx.wavelength_m)
                # the phase left after removing the true Doppler stays small, so unwrapping
                # cannot slip on a weak block; its slope at the centre is the error
                rest = np.unwrap(np.angle(pb[sl] * np.exp(-2j * np.pi * f_true * (tb[sl] - tb[c]))))
                f_meas = f_true + np.polyfit(tb[sl] - tb[c], rest, 2)[1] / (2 * np.pi)
                errs.append(f_meas - f_true)
            # 0.3 s of random LTE load: about 0.05 Hz rms of self-noise in this estimate
            self.assertLess(np.max(np.abs(errs)), 0.1, (name, errs))

    def test_echo_array_phase_is_steering_vector(self):
        sc = echo_only(duration_s=0.4)
        syn = scene.ReceiverSynth(sc, 0, FS, seed=2)
        y = syn.generate(int(0.4 * FS))
        rx = sc.receivers[0]
        for t0 in (0.05, 0.2, 0.35):
            sl = slice(int((t0 - 0.005) * FS), int((t0 + 0.005) * FS))
            snap = np.array([np.vdot(y[1][sl], y[1 + m][sl]) for m in range(rx.num_elements)])
            p = sc.target.position(t0)
            # the plane wave's angle seen from the array centre (the exact wavefront's
            # least-squares slope: test_element_phases_from_exact_path_lengths)
            sv = geometry.steering_vector(geometry.angle_of_arrival_deg(p, rx.array_centre_m,
                                                                        rx.axis_deg),
                                          rx.num_elements, rx.spacing_m, rx.wavelength_m)
            err = np.angle(snap * np.conj(sv))
            self.assertLess(np.max(np.abs(err)), 0.01, (t0, err))

    def test_echo_delay_is_the_bistatic_delay(self):
        # echo only; the lag of the surveillance/reference cross-correlation peak
        sc = echo_only(duration_s=0.2)
        syn = scene.ReceiverSynth(sc, 0, FS, seed=1)
        y = syn.generate(int(0.2 * FS))
        rx = sc.receivers[0]
        p = sc.target.position(0.1)
        tau = (geometry.bistatic_range_m(p, rx.illuminator_m, rx.position_m) - rx.baseline_m) / \
            geometry.SPEED_OF_LIGHT_MPS * FS
        # remove the Doppler, then the fractional lag from a parabola through the peak
        ph, tb, _ = block_phase(y, 250)
        derot = np.exp(-1j * np.interp(np.arange(y.shape[1]) / FS, tb, ph))
        s = y[1] * derot
        lags = np.arange(-3, 4)
        r = np.array([np.abs(np.vdot(np.roll(y[0], l), s)) for l in lags])
        i = int(np.argmax(r))
        frac = 0.5 * (r[i - 1] - r[i + 1]) / (r[i - 1] - 2 * r[i] + r[i + 1])
        self.assertAlmostEqual(lags[i] + frac, tau, delta=0.1)

    def test_echo_visible_after_integration_below_noise_per_sample(self):
        sc = scene.preset_scene("u-shape", leakage_dnr_db=None, clutter_paths=0, duration_s=0.5)
        syn = scene.ReceiverSynth(sc, 0, FS, seed=3)
        self.assertLess(syn.echo_snr_db(0.25), -5)
        y = syn.generate(int(0.5 * FS))
        rx = sc.receivers[0]
        f_true = geometry.bistatic_doppler_hz(sc.target.position(0.25), sc.target.velocity(0.25),
                                              rx.illuminator_m, rx.position_m, rx.wavelength_m)
        z = (y[1] * np.conj(y[0])).reshape(-1, 250).sum(axis=1)  # 10 kHz, lag 0
        spec = np.abs(np.fft.fftshift(np.fft.fft(z))) ** 2
        f = np.fft.fftshift(np.fft.fftfreq(len(z), 250 / FS))
        k = int(np.argmin(np.abs(f - f_true)))
        peak = spec[k - 1:k + 2].max()
        floor = np.median(spec[np.abs(f) > 300])
        self.assertGreater(10 * np.log10(peak / floor), 15)
        # rotor micro-Doppler sidebands reach out to ~800 Hz, weaker than the body
        far = spec[(np.abs(f - f_true) > 300) & (np.abs(f - f_true) < 900)]
        self.assertLess(far.max(), peak)

    def test_levels(self):
        sc = scene.preset_scene("u-shape", duration_s=0.2)
        syn = scene.ReceiverSynth(sc, 0, FS, seed=4)
        y = syn.generate(int(0.2 * FS))
        ref_db = 10 * np.log10(np.mean(np.abs(y[0]) ** 2))
        self.assertAlmostEqual(ref_db, 55.0, delta=1.0)
        for m in range(1, 5):  # leakage 52 dB plus clutter (15..35 dB)
            self.assertAlmostEqual(10 * np.log10(np.mean(np.abs(y[m]) ** 2)), 52.0, delta=1.5)
        sc0 = scene.preset_scene("u-shape", duration_s=0.2, leakage_dnr_db=None, clutter_paths=0,
                                 reference_multipath_paths=0, rotors=0, target_rcs_m2=1e-12)
        n = scene.ReceiverSynth(sc0, 0, FS, seed=4, fresh_noise=False).generate(int(0.2 * FS))
        self.assertAlmostEqual(np.mean(np.abs(n[1:]) ** 2), 1.0, delta=0.03)  # unit noise
        c = np.corrcoef(n[1], n[2])[0, 1]
        self.assertLess(abs(c), 0.01)  # independent per element

    @needs_shared_data("f1860_s1.92_g0_1s_strong.bin")
    def test_capture_illuminator(self):
        # the real downlink as the illuminator: same physics, the echo's Doppler still exact
        cap = "capture:" + os.path.join(shared_data_dir(), "f1860_s1.92_g0_1s_strong.bin")
        sc = echo_only(duration_s=0.6)
        syn = scene.ReceiverSynth(sc, 0, FS, seed=5, illuminator=cap)
        y = syn.generate(int(0.6 * FS))
        ph, tb, _ = block_phase(y, 2500)
        c = len(tb) // 2
        k = np.polyfit(tb[c - 200:c + 200] - tb[c], ph[c - 200:c + 200], 2)
        rx = sc.receivers[0]
        f_true = geometry.bistatic_doppler_hz(sc.target.position(tb[c]), sc.target.velocity(tb[c]),
                                              rx.illuminator_m, rx.position_m, rx.wavelength_m)
        self.assertAlmostEqual(k[1] / (2 * np.pi), f_true, delta=0.05)
        self.assertAlmostEqual(10 * np.log10(np.mean(np.abs(y[0]) ** 2)), 55.0, delta=1.0)
        with self.assertRaises(ValueError):
            scene.ReceiverSynth(sc, 0, FS, illuminator="radio")

    def test_chunking_does_not_change_samples(self):
        # GNU Radio asks for whatever its buffers allow: the stream, noise included, must not
        # depend on it (a simulation is reproducible from its seed)
        sc = scene.preset_scene("triangle", duration_s=0.2, extra_movers=True)
        for fresh in (False, True):
            a = scene.ReceiverSynth(sc, 1, FS, seed=8, fresh_noise=fresh)
            b = scene.ReceiverSynth(sc, 1, FS, seed=8, fresh_noise=fresh)
            ya = a.generate(300000)
            yb = np.concatenate([b.generate(n) for n in (4096, 65536, 70001, 131072, 29295)],
                                axis=1)
            self.assertEqual(ya.shape, yb.shape)
            # the noise is exact; the echo's in-chunk delay correction leaves < 0.03 (-33 dB
            # below the unit noise); scene_source always asks for whole chunks (bit-exact)
            np.testing.assert_allclose(ya, yb, atol=0.03)
            c = scene.ReceiverSynth(sc, 1, FS, seed=9, fresh_noise=fresh).generate(300000)
            self.assertGreater(np.max(np.abs(ya - c)), 1.0)  # another seed, other noise

    def test_cxx_echo_kernel_matches_the_numpy_reference(self):
        """The C++ echo kernel (echo_synth) against the numpy synthesis on the same scene: every
        echo term (body with rotors, ground bounce, movers; array phases, element gain errors,
        a clock offset), the static paths off in the surveillance rows so that the echoes are
        what is compared; the chunks of scene_source and an uneven split."""
        rx = [scene.ReceiverSite("rx1", (0.0, 0.0), (-140.0, 145.0), 1.85e9, 4,
                                 phase_errors_deg=(0, 10, -20, 5), gain_errors_db=(0, 1, -1, 0.5),
                                 clock_ppm=2.0),
              scene.ReceiverSite("rx2", (40.0, 0.0), (230.0, -100.0), 1.87e9, 1)]
        sc = scene.Scene(receivers=rx, target=scene.preset_trajectory("u-shape"), duration_s=0.3,
                         movers=scene.preset_movers(), noise=False, leakage_dnr_db=None,
                         clutter_paths=0, echo_multipath_db=-6.0, target_rcs_m2=1.0)
        for index in (0, 1):
            for sizes in ((65536,) * 4, (4096, 70001, 131072, 29295)):
                out = {}
                for kernel in ("numpy", "cxx"):
                    syn = scene.ReceiverSynth(sc, index, FS, seed=4, echo_kernel=kernel)
                    out[kernel] = np.concatenate([syn.generate(n) for n in sizes], axis=1)
                ref, got = out["numpy"][1:], out["cxx"][1:]
                rms = np.sqrt(np.mean(np.abs(ref) ** 2))
                self.assertGreater(rms, 0.3)                  # the echoes are there
                # float32 rounding of both: ~2e-6 of the echoes' level (an element phase step
                # 1e-4 off gives 1.3e-3, no rotors 1.9)
                self.assertLess(np.max(np.abs(got - ref)), 1e-4 * rms)
                np.testing.assert_allclose(out["cxx"][0], out["numpy"][0], atol=2e-3)
        with self.assertRaises(ValueError):
            scene.ReceiverSynth(sc, 0, FS, echo_kernel="fortran")

    def test_period_repeats_static_paths_and_keeps_the_echo(self):
        """period_s (the simulation GUI's cheaper source): the first period is the plain
        synthesis (static paths, echo, rotors; noise off, past the filter's start-up); after it
        the illuminator, static paths and noise repeat, times the LO phasor, and the echo is
        the only change."""
        fs = 1.92e6
        sc = scene.preset_scene("u-shape", elements=2, noise=False)
        plain = scene.ReceiverSynth(sc, 1, fs, seed=3)
        periodic = scene.ReceiverSynth(sc, 1, fs, seed=3, period_s=0.1)
        chunk = scene.ReceiverSynth.CHUNK
        P, L = -(-int(0.1 * fs) // chunk) * chunk, plain.num_taps   # 0.1 s in whole chunks
        ya, yb = plain.generate(P), periodic.generate(P)
        # float32 rounding of the 55 dB direct path (~560): 1e-3 is -60 dB below the unit noise
        np.testing.assert_allclose(yb[:, L:], ya[:, L:], atol=2e-3)
        for rcs, rotors in ((0.0, 0), (sc.target_rcs_m2, sc.rotors)):
            s2 = scene.Scene(**{**sc.__dict__, "noise": True, "target_rcs_m2": rcs,
                                "rotors": rotors})
            syn = scene.ReceiverSynth(s2, 1, fs, seed=3, period_s=0.1)
            y = syn.generate(2 * P)
            lo = np.exp(2j * np.pi * syn.cfo_hz * P / fs)
            change = np.abs(y[:, P:] - y[:, :P] * lo)
            if rcs == 0:
                self.assertLess(change.max(), 2e-3)       # everything static repeats
            else:
                # the echo moved (-15..-25 dB per sample): surveillance changes, reference not
                self.assertLess(change[0].max(), 2e-3)
                self.assertGreater(np.sqrt(np.mean(change[1:] ** 2)), 0.02)
        with self.assertRaises(ValueError):
            scene.ReceiverSynth(sc, 0, fs, period_s=0.0)

    def test_presets_geometry(self):
        for name in scene.PRESETS:
            tr = scene.preset_trajectory(name)
            self.assertTrue(20 <= tr.duration_s <= 40, (name, tr.duration_s))
            t = np.arange(0, tr.duration_s, 0.01)
            p, v = tr.position(t), tr.velocity(t)
            speed = np.linalg.norm(v, axis=1)
            self.assertTrue(np.all(speed < 4.01) and np.median(speed) >= 2.0, name)
            self.assertGreater(p[:, 1].min(), 15.0)  # never on/over the arrays' axis line
            for rx in scene.preset_receivers():
                d = np.linalg.norm(p - rx.position_m, axis=1)
                self.assertTrue(15 < d.min() and d.max() < 65, (name, rx.name, d.min(), d.max()))
            # velocity is the derivative of position
            num = np.gradient(p, t, axis=0)
            self.assertLess(np.max(np.abs(num[5:-5] - v[5:-5])), 0.01)
        rxs = scene.preset_receivers()
        self.assertAlmostEqual(rxs[0].baseline_m, 200, delta=5)
        self.assertAlmostEqual(rxs[1].baseline_m, 215, delta=1)  # the paper: about 220 m
        self.assertAlmostEqual(rxs[0].spacing_m, 0.081, delta=0.001)

    def test_user_waypoints_and_truth(self):
        tr = scene.WaypointTrajectory([[0, 30], [30, 30], [30, 60]], [2.0, 4.0], turn_s=0.5)
        self.assertAlmostEqual(tr.duration_s, 15 + 7.5)
        np.testing.assert_allclose(tr.position(0.0), [0, 30], atol=1e-6)
        np.testing.assert_allclose(tr.velocity(2.0), [2, 0], atol=1e-6)
        np.testing.assert_allclose(tr.velocity(20.0), [0, 4], atol=1e-6)
        sc = scene.Scene(receivers=scene.preset_receivers(), target=tr, duration_s=1.0)
        truth = sc.truth()
        self.assertEqual(truth.shape, (101, 3))
        np.testing.assert_allclose(np.diff(truth[:, 0]), 0.01)
        np.testing.assert_allclose(truth[50, 1:], [1.0, 30.0], atol=1e-6)
        with self.assertRaises(ValueError):
            scene.WaypointTrajectory([[0, 0]], 1.0)
        with self.assertRaises(ValueError):
            scene.WaypointTrajectory([[0, 0], [1, 1]], -1.0)
        with self.assertRaises(ValueError):
            scene.preset_trajectory("circle")

    def test_scene_file(self):
        import tempfile
        import warnings
        from gnuradio.bistatic import simulate
        from gnuradio.bistatic.scenario import ScenarioError
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "mine.yml")

            def load(text, **kw):
                with open(path, "w") as f:
                    f.write(text)
                return simulate.read_scene(path, **kw)

            sc = load("""
receivers:
  - {name: a, position_m: [0, 0], illuminator_m: [100, 100], carrier_hz: 2.0e9,
     array: {num_elements: 3, axis_deg: 30}}
  - {name: b, position_m: [50, 0], illuminator_m: [-80, 90], carrier_hz: 1.8e9}
target: {waypoints_m: [[0, 30], [30, 30]], speeds_mps: 2.0, rcs_m2: 0.05}
site_dnr_db: 40
""", elements=2)
            self.assertEqual([r.name for r in sc.receivers], ["a", "b"])
            self.assertEqual(sc.receivers[0].num_elements, 3)
            self.assertEqual(sc.receivers[1].num_elements, 2)  # from elements=
            self.assertAlmostEqual(sc.receivers[0].axis_deg, 30.0)
            self.assertAlmostEqual(sc.receivers[0].spacing_m, geometry.wavelength_m(2.0e9) / 2)
            self.assertAlmostEqual(sc.duration_s, 15.0)
            self.assertAlmostEqual(sc.target_rcs_m2, 0.05)
            self.assertAlmostEqual(sc.site_dnr_db, 40.0)
            np.testing.assert_allclose(sc.target.position(0.0), [0, 30], atol=1e-6)
            # everything optional: the preset fills in; unknown keys are warned about
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                sc = load("duration_s: 3\nweather: rain\n", preset="triangle")
            self.assertTrue(any("weather" in str(x.message) for x in w))
            self.assertEqual(sc.duration_s, 3.0)
            np.testing.assert_allclose(sc.receivers[1].illuminator_m,
                                       scene.preset_receivers()[1].illuminator_m)
            for bad, what in (("target: {waypoints_m: [[0, 0], [0, 0]]}", "equal"),
                              ("receivers: [{position_m: [0, 0], illuminator_m: [0, 0], "
                               "carrier_hz: 1e9}]", "illuminator at the receiver"),
                              ("receivers: [{position_m: [0, 0], illuminator_m: [9, 9]}]",
                               "carrier_hz"),
                              ("target: {waypoints_m: [[0, 0], [5, 5]], rcs_m2: -1}", "rcs_m2"),
                              ("[1, 2", "YAML")):
                with self.assertRaisesRegex(ScenarioError, what):
                    load(bad)

    def test_scene_file_harder_world_keys(self):
        import tempfile
        from gnuradio.bistatic import simulate
        from gnuradio.bistatic.scenario import ScenarioError
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "hard.yml")

            def load(text):
                with open(path, "w") as f:
                    f.write(text)
                return simulate.read_scene(path)

            sc = load("""
receivers:
  - {name: a, position_m: [0, 0], illuminator_m: [100, 100], carrier_hz: 2.0e9, clock_ppm: 1.5,
     array: {num_elements: 2, phase_errors_deg: [0, 10], gain_errors_db: [0, -1]}}
  - {name: b, position_m: [50, 0], illuminator_m: [-80, 90], carrier_hz: 1.8e9}
target: {waypoints_m: [[0, 30], [30, 30], [30, 50]], speeds_mps: 3.0, hold_s: [0, 2, 0]}
echo_multipath_db: -10
""")
            a, b = sc.receivers
            np.testing.assert_allclose(a.element_gain, [1, 10 ** (-1 / 20) * np.exp(1j * np.radians(10))])
            self.assertEqual((a.clock_ppm, b.clock_ppm, b.element_gain), (1.5, None, None))
            self.assertAlmostEqual(sc.duration_s, 50 / 3 + 2, places=6)
            self.assertEqual(sc.echo_multipath_db, -10)
            for bad in ("receivers: [{position_m: [0, 0], illuminator_m: [9, 9], carrier_hz: 1e9, "
                        "array: {num_elements: 3, phase_errors_deg: [1, 2]}}]",
                        "target: {waypoints_m: [[0, 0], [5, 5]], hold_s: -1}"):
                with self.assertRaisesRegex(ScenarioError, "hard.yml"):
                    load(bad)

    # -- truth Doppler from the path phases, hand-derived cases ------------------------------
    def head_on_scene(self, elements=1, **kw):
        """Receiver at the origin, eNB 200 m behind it on the -x axis, the drone on +x flying
        straight at the receiver at 3 m/s: R_tx + R_rx - L = 2 x, so the bistatic Doppler is
        2 v / lambda exactly (37.02 Hz at 1.85 GHz), at every point of the flight."""
        rxs = [scene.ReceiverSite("rx1", (0.0, 0.0), (-200.0, 0.0), 1.85e9, elements,
                                  axis_deg=90.0, cfo_hz=40.0, **kw),
               scene.ReceiverSite("rx2", (0.0, 30.0), (0.0, 250.0), 1.87e9, elements)]
        traj = scene.WaypointTrajectory([[60.0, 0.0], [20.0, 0.0]], 3.0, turn_s=0.0)
        return scene.Scene(receivers=rxs, target=traj, duration_s=1.2, noise=False,
                           leakage_dnr_db=None, clutter_paths=0, reference_multipath_paths=0,
                           rotors=0)

    def test_truth_doppler_head_on_closed_form(self):
        sc = self.head_on_scene()
        lam = 299792458.0 / 1.85e9
        t = np.arange(0.0, 1.2, 0.05)
        f = sc.truth_doppler_hz(t)
        np.testing.assert_allclose(f["rx1"], 2 * 3.0 / lam, atol=1e-6)
        # rx2 north of the flight line: the drone at (x, 0) moving -x; eNB at (0, 250):
        # d/dt (|p - tx| + |p - rx|) = -v (x / R_tx + x / R_rx)
        x = 60.0 - 3.0 * t
        rate = -3.0 * (x / np.hypot(x, 250.0) + x / np.hypot(x, 30.0))
        np.testing.assert_allclose(f["rx2"], -rate / (299792458.0 / 1.87e9), atol=1e-6)
        # a site whose clock runs 50 ppm fast measures the Doppler 50 ppm low
        sc.receivers[0].clock_ppm = 50.0
        np.testing.assert_allclose(sc.truth_doppler_hz(t)["rx1"], 2 * 3.0 / lam / (1 + 50e-6),
                                   rtol=1e-9)

    def test_truth_doppler_is_the_signal_phase(self):
        """The Doppler measured from the simulated samples' phase (surveillance times the
        conjugate reference, the LO offset cancels) is the closed form 2 v / lambda."""
        fs = 1.92e6
        sc = self.head_on_scene()
        syn = scene.ReceiverSynth(sc, 0, fs, seed=3)
        y = syn.generate(int(sc.duration_s * fs))
        blk = 1920
        p = (y[1] * np.conj(y[0]))[: len(y[0]) // blk * blk].reshape(-1, blk).sum(axis=1)
        tb = (np.arange(len(p)) + 0.5) * blk / fs
        ph = np.unwrap(np.angle(p))
        f_meas = np.polyfit(tb[100:-100], ph[100:-100], 1)[0] / (2 * np.pi)
        lam = 299792458.0 / 1.85e9
        self.assertAlmostEqual(f_meas, 2 * 3.0 / lam, delta=0.05)
        # the same with a 20 ppm clock offset: the LO moves by 37 kHz, the Doppler by 20 ppm
        sc.receivers[0].clock_ppm = 20.0
        syn = scene.ReceiverSynth(sc, 0, fs, seed=3)
        y = syn.generate(int(sc.duration_s * fs))
        self.assertAlmostEqual(syn.cfo_hz, 40.0 + 20e-6 * 1.85e9, places=6)
        p = (y[1] * np.conj(y[0]))[: len(y[0]) // blk * blk].reshape(-1, blk).sum(axis=1)
        f_meas = np.polyfit(tb[100:-100], np.unwrap(np.angle(p))[100:-100], 1)[0] / (2 * np.pi)
        self.assertAlmostEqual(f_meas, sc.truth_doppler_hz(0.6)["rx1"], delta=0.05)

    def test_element_gain_errors(self):
        """Element m relative to element 0: the steering phase (broadside here: 0) times the
        element's complex gain ratio."""
        ph, gd = (0.0, 12.0, -17.0, 5.0), (0.0, 1.5, -0.7, 2.0)
        sc = self.head_on_scene(elements=4, phase_errors_deg=ph, gain_errors_db=gd)
        # the drone near element 0's broadside (axis 90 deg, drone on +x, 60 m): the
        # steering phase of the angle seen from the array centre, 0.5 deg per element
        syn = scene.ReceiverSynth(sc, 0, FS, seed=4)
        y = syn.generate(int(0.2 * FS))
        rx = sc.receivers[0]
        sv = geometry.steering_vector(geometry.angle_of_arrival_deg(
            sc.target.position(0.1), rx.array_centre_m, rx.axis_deg), 4, rx.spacing_m,
            rx.wavelength_m)
        for m in range(1, 4):
            r = np.vdot(y[1], y[1 + m]) / np.vdot(y[1], y[1])
            steer_deg = np.degrees(np.angle(sv[m] / sv[0]))
            self.assertAlmostEqual(np.degrees(np.angle(r)), ph[m] + steer_deg, delta=0.2)
            self.assertAlmostEqual(20 * np.log10(abs(r)), gd[m], delta=0.02)
        with self.assertRaises(ValueError):
            scene.ReceiverSite("rx", (0, 0), (100, 0), 1.85e9, 4, phase_errors_deg=(1, 2))

    def test_element_phases_from_exact_path_lengths(self):
        """A drone 18 m from an 8-element array, 56 deg off its axis: element m's echo phase
        relative to element 0 is -2 pi (|p - e_m| - |p - e_0|) / lambda of the exact path
        lengths (a spherical wavefront). The least-squares phase slope over the elements is the
        cosine seen from the array centre; seen from element 0 it is 0.24 rad (14 deg) steeper
        across the array at this range, which a bearing takes for 0.6 deg."""
        lam = 299792458.0 / 1.85e9
        rx = scene.ReceiverSite("rx1", (0.0, 0.0), (-200.0, 0.0), 1.85e9, 8, axis_deg=0.0)
        p0 = np.array([10.0, 15.0])
        traj = scene.WaypointTrajectory([p0, p0 + [0.0, 0.05]], 0.1, turn_s=0.0)
        sc = scene.Scene(receivers=[rx], target=traj, duration_s=0.3, noise=False,
                         leakage_dnr_db=None, clutter_paths=0, reference_multipath_paths=0,
                         rotors=0)
        y = scene.ReceiverSynth(sc, 0, FS, seed=5).generate(int(0.2 * FS))
        p = traj.position(0.1)       # mid-record; the drone moves 1 cm over it
        measured, exact = element_phase_slopes(y, rx, p, lam)
        from_element0 = 2 * np.pi * rx.spacing_m / lam * p[0] / np.linalg.norm(p)
        self.assertGreater(abs(exact - from_element0) * 7, 0.2)
        self.assertAlmostEqual(measured, exact, delta=0.003)

    def test_direct_path_phases_from_the_array_centre(self):
        """The direct path leaking into an 8-element array from an eNB 25 m away, 60 deg off
        the axis: its least-squares phase slope over the elements is that of the exact path
        lengths |tx - e_m| (the angle seen from the centre), not element 0's angle (0.07 rad
        across the array apart here)."""
        lam = 299792458.0 / 1.85e9
        tx = 25.0 * np.array([math.cos(math.radians(60)), math.sin(math.radians(60))])
        rx = scene.ReceiverSite("rx1", (0.0, 0.0), tx, 1.85e9, 8, axis_deg=0.0)
        traj = scene.WaypointTrajectory([[400.0, 300.0], [400.0, 301.0]], 1.0, turn_s=0.0)
        sc = scene.Scene(receivers=[rx], target=traj, duration_s=0.2, noise=False,
                         leakage_dnr_db=40.0, clutter_paths=0, reference_multipath_paths=0,
                         rotors=0, target_rcs_m2=1e-12)
        y = scene.ReceiverSynth(sc, 0, FS, seed=6).generate(int(0.1 * FS))
        measured, exact = element_phase_slopes(y, rx, tx, lam)
        from_element0 = 2 * np.pi * rx.spacing_m / lam * math.cos(math.radians(60))
        self.assertGreater(abs(exact - from_element0) * 7, 0.05)
        self.assertAlmostEqual(measured, exact, delta=0.002)

    def test_ground_bounce(self):
        """The bounce adds a copy -level dB below the echo, Doppler-shifted by the rate of its
        extra path (hand-derived: d/dt [sqrt(x^2 + 25^2) - sqrt(x^2 + 15^2)], x = 60 - 3 t)."""
        fs, dur = 1.92e6, 4.0
        sc = self.head_on_scene()
        sc = scene.Scene(**{**sc.__dict__, "duration_s": dur, "echo_multipath_db": -6.0})
        syn = scene.ReceiverSynth(sc, 0, fs, seed=3)
        y = syn.generate(int(dur * fs))
        blk = 1920   # 1 kHz after summing blocks of 1 ms
        z = (y[1] * np.conj(y[0])).reshape(-1, blk).sum(axis=1)
        nfft = 1 << 16
        spec = np.abs(np.fft.fft(z * np.hanning(len(z)), nfft))
        freqs = np.fft.fftfreq(nfft, blk / fs)
        lam = 299792458.0 / 1.85e9
        x = 60.0 - 3.0 * dur / 2
        extra_rate = -3.0 * (x / np.hypot(x, 25.0) - x / np.hypot(x, 15.0))
        f_echo, f_bounce = 2 * 3.0 / lam, 2 * 3.0 / lam - extra_rate / lam
        self.assertGreater(abs(f_bounce - f_echo), 0.8)   # a separate line at 4 s resolution

        def peak(f0):
            near = np.abs(freqs - f0) < 0.15
            k = np.argmax(np.where(near, spec, 0))
            return freqs[k], spec[k]
        (fe, ae), (fb, ab) = peak(f_echo), peak(f_bounce)
        self.assertAlmostEqual(fe, f_echo, delta=0.05)
        self.assertAlmostEqual(fb, f_bounce, delta=0.1)
        self.assertAlmostEqual(20 * np.log10(ab / ae), -6.0, delta=1.5)

    def test_hover_hold(self):
        traj = scene.WaypointTrajectory([[0, 0], [20, 0], [20, 20]], 4.0, turn_s=0.3,
                                        hold_s=[0, 3.0, 0])
        self.assertAlmostEqual(traj.duration_s, 10.0 + 3.0, places=6)
        # at the middle of the 3 s hover (5 s .. 8 s) the drone stands at the corner
        np.testing.assert_allclose(traj.position(6.5), [20, 0], atol=1e-3)
        np.testing.assert_allclose(traj.velocity(6.5), [0, 0], atol=1e-3)
        np.testing.assert_allclose(np.linalg.norm(traj.velocity(2.5)), 4.0, atol=1e-3)


if __name__ == "__main__":
    main()
