# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""GNU Radio source of one receiver of a simulated scene (see scene.py).

Outputs 1 + M complex streams: out0 the reference channel, out1..M the
surveillance array elements, at sample_rate_hz, unit noise power per channel
times output_scale. With a finite duration the stream ends with the tag "eos"
(PMT_T) on the last item of every output, then the block is done. Samples are
made chunk by chunk: memory does not grow with the duration.
"""

import math

import numpy as np
from gnuradio import gr
import pmt


def make_scene(scene="u-shape", elements=4, duration_s=None, extra_movers=False):
    """A Scene from a preset name (scene.PRESETS) or a Scene passed through."""
    # imported here, not with the package: scene pulls in scipy (0.1 s of every `track`)
    from . import scene as scene_mod
    if isinstance(scene, scene_mod.Scene):
        return scene
    if isinstance(scene, str):
        return scene_mod.preset_scene(scene, elements=int(elements), duration_s=duration_s,
                                      extra_movers=bool(extra_movers))
    raise ValueError(f"scene must be a preset name {scene_mod.PRESETS} or a Scene, got {scene!r}")


class scene_source(gr.sync_block):
    """Simulated receiver: LTE-like (or captured) illuminator, direct path, clutter,
    drone echo with rotor micro-Doppler, optional movers, noise.

    scene: preset name ("u-shape", "triangle") or a scene.Scene; receiver_index:
    which receiver of the scene; duration_s: None = the scene's duration, <= 0 or
    inf = endless (no "eos"); output_scale multiplies every output; period_s: None, or the
    period after which the illuminator, the static paths and the noise repeat (computed once,
    see scene.ReceiverSynth: a fifth to a third less CPU; the echoes stay exact).
    """

    def __init__(self, scene="u-shape", receiver_index=0, sample_rate_hz=2.5e6, seed=1,
                 duration_s=None, elements=4, extra_movers=False, illuminator="synthetic",
                 output_scale=1.0, period_s=None):
        from . import scene as scene_mod
        endless = duration_s is not None and (duration_s <= 0 or math.isinf(duration_s))
        sc = make_scene(scene, elements, None if endless else duration_s, extra_movers)
        if duration_s is not None and not endless and isinstance(scene, scene_mod.Scene):
            sc = scene_mod.Scene(**{**sc.__dict__, "duration_s": float(duration_s)})
        self.scene = sc
        self.synth = scene_mod.ReceiverSynth(sc, int(receiver_index), sample_rate_hz, seed,
                                             illuminator, period_s=period_s)
        if not (np.isfinite(output_scale) and output_scale > 0):
            raise ValueError(f"output_scale must be positive, got {output_scale}")
        self.output_scale = np.float32(output_scale)
        self.total_samples = None if endless else self.synth.total_samples
        gr.sync_block.__init__(self, name="bistatic_scene_source", in_sig=None,
                               out_sig=[np.complex64] * self.synth.num_channels)
        self.set_min_output_buffer(1 << 16)
        self._done = 0
        self._pending, self._pending_pos = None, 0

    @property
    def num_channels(self):
        return self.synth.num_channels

    @property
    def receiver(self):
        return self.synth.rx

    @property
    def samples_done(self):
        return self._done

    def work(self, input_items, output_items):
        if self.total_samples is not None and self._done >= self.total_samples:
            return -1
        if self._pending is None or self._pending_pos >= self._pending.shape[1]:
            # synthesize whole chunks whatever GNU Radio asks for: the samples then do not
            # depend on the scheduler's call sizes (a simulation is reproducible)
            n = self.synth.CHUNK
            if self.total_samples is not None:
                n = min(n, self.total_samples - self._done)
            self._pending = self.synth.generate(n)
            if self.output_scale != 1:
                self._pending *= self.output_scale
            self._pending_pos = 0
        a = self._pending_pos
        n = min(len(output_items[0]), self._pending.shape[1] - a)
        for c in range(self.synth.num_channels):
            output_items[c][:n] = self._pending[c, a:a + n]
        self._pending_pos += n
        self._done += n
        if self.total_samples is not None and self._done >= self.total_samples:
            for c in range(self.synth.num_channels):
                self.add_item_tag(c, self.nitems_written(c) + n - 1, pmt.intern("eos"), pmt.PMT_T)
        return n
