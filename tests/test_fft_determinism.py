#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The same recording through the receiver chain twice gives byte-identical detections, whatever
FFTW's wisdom (issue 10, item 2).

GNU Radio's FFT wrappers plan with FFTW_MEASURE: the algorithm is chosen by timing and kept in
~/.gr_fftw_wisdom, so with a fresh wisdom file two runs could use different plans and detect
Doppler values differing by up to 2e-4 Hz (and hops crossing the threshold). Each run here is a
process with its own empty HOME; the second also has GNU Radio plan FFTs of the chain's sizes
first, by timing, so that measured wisdom for them is loaded in the process (which FFTW_ESTIMATE
would take if it were not set aside).
"""

import os
import subprocess
import sys
import tempfile

from gnuradio.bistatic.testing import SimulatedScene, main

RUN = r"""
import sys
import pmt
from gnuradio import blocks, fft, gr
from gnuradio.bistatic import receiver_chain
if sys.argv[2] == "measured-first":  # before the chain's blocks plan theirs
    d = receiver_chain(sys.argv[1], 0).detector  # for its sizes
    caf = 2 * round(d.decimated_rate_hz() * d.window_s())  # oversample 2 (caf_kernel.h)
    plans = [fft.fft_vcc(n, forward, [], False) for n in (1024, 2048, 4096, caf)
             for forward in (True, False)]
chain = receiver_chain(sys.argv[1], 0)
tb = gr.top_block()
dbg = blocks.message_debug()
tb.msg_connect(chain, "detections", dbg, "store")
tb.run()
with open(sys.argv[3], "wb") as f:  # not stdout: GNU Radio logs there
    f.write(b"".join(pmt.serialize_str(dbg.get_message(i)) for i in range(dbg.num_messages())))
"""


class test_fft_determinism(SimulatedScene):
    PREFIX = "bistatic_fft_"
    SCENES = {"sim": ["--duration", "3", "--elements", "1", "--datatype", "cf32_le"]}

    def detections(self, mode):
        home = tempfile.mkdtemp(dir=self.tmp, prefix="home_")  # no wisdom file
        env = dict(os.environ, HOME=home)
        out = os.path.join(home, "detections.bin")
        p = subprocess.run([sys.executable, "-c", RUN, self.scenario, mode, out], env=env,
                           capture_output=True, text=True, timeout=600)
        self.assertEqual(p.returncode, 0, p.stderr[-2000:])
        with open(out, "rb") as f:
            return f.read()

    def test_same_detections_whatever_the_wisdom(self):
        first = self.detections("fresh")
        self.assertGreater(len(first), 1000)  # the hops' messages
        for mode in ("fresh", "measured-first"):
            self.assertTrue(self.detections(mode) == first, f"{mode}: detections differ")


if __name__ == "__main__":
    main()
