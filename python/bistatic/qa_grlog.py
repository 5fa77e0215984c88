#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""grlog: the blocks' warnings go through GNU Radio's logger (its format, its level), a warning
repeated 1000 times comes out rate-limited, and one summary line gives the count."""

import os
import subprocess
import sys
import unittest

PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable

# 1000 identical bad messages into a real doppler_gapfill block in a flowgraph (its warning
# names the block), then the flowgraph's end (stop() writes the summary)
SCRIPT = r'''
import pmt
from gnuradio import blocks, gr
from gnuradio.bistatic import doppler_gapfill
tb = gr.top_block()
src = blocks.message_strobe(pmt.intern("not a dict"), 1000)
fill = doppler_gapfill("rx1")
fill.set_block_alias("gapfill_rx1")
tb.msg_connect(src, "strobe", fill, "detections")
for _ in range(1000):
    fill.handle_detections(pmt.intern("not a dict"))
tb.start()
tb.stop()
tb.wait()
print("count", fill.log.count("bad detections message"))
'''


class qa_grlog(unittest.TestCase):
    def run_script(self, level=None):
        env = dict(os.environ)
        env.pop("GR_CONF_LOG_LOG_LEVEL", None)
        if level:
            env["GR_CONF_LOG_LOG_LEVEL"] = level
        # GR's console sink is stdout or stderr depending on its config: read both
        p = subprocess.run([PYTHON, "-c", SCRIPT], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=60, env=env)
        self.assertEqual(p.returncode, 0, p.stdout[-2000:])
        self.assertIn("count 1000", p.stdout)
        return [ln for ln in p.stdout.splitlines() if "gapfill_rx1" in ln]

    def test_repeated_warning_rate_limited_with_summary(self):
        lines = self.run_script()
        warnings = [ln for ln in lines if ":warning:" in ln]
        # 3 shown (the 1000 arrive within a second: every_s = 10 s), then the summary
        self.assertEqual(len(warnings), 4, "\n".join(lines))
        self.assertTrue(all(ln.startswith("gapfill_rx1 :warning: ") for ln in warnings), lines)
        self.assertIn("at most one every 10 s", warnings[2])
        self.assertIn("1000 times in all: bad detections message", warnings[3])

    def test_obeys_gr_log_level(self):
        self.assertEqual(self.run_script("error"), [])

    def test_rate_limit_by_the_clock(self):
        from gnuradio.bistatic.grlog import BlockLog
        now = [0.0]
        shown = []

        class Logger:                       # stands for gr.logger: what reaches it
            warn = staticmethod(shown.append)

        log = BlockLog("qa_grlog_clock", every_s=10.0, burst=3, clock=lambda: now[0])
        log._logger = Logger()
        for k in range(100):                # one a second for 100 s
            now[0] = float(k)
            log.warning("hop %d late", k, key="late")
        # 0, 1, 2, then one every 10 s: 12, 22, ..., 92 each with the count not shown
        self.assertEqual(len(shown), 3 + 9, shown)
        self.assertEqual(shown[3], "hop 12 late (9 more like it not shown)")
        self.assertEqual(shown[-1], "hop 92 late (9 more like it not shown)")
        log.summary()
        self.assertEqual(shown[-1], "100 times in all: late")
        self.assertEqual(log.count("late"), 100)


if __name__ == "__main__":
    unittest.main()
