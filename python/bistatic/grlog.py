# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""GNU Radio's logger for the Python blocks, with repeated warnings rate-limited.

A flowgraph's blocks log through ``gr.logger(<block alias>)``: GR's format, GR's level
(``GR_CONF_LOG_LOG_LEVEL``, the ``[LOG]`` section of the GR config) and GR's sinks, like the C++
blocks. A warning that repeats (a bad message every hop, an unknown receiver's detections) is
shown the first ``burst`` times, then at most once every ``every_s`` seconds with the count of
those not shown, and ``summary()`` (the block's ``stop()``) says once how many there were in all.

    self.log = BlockLog(self)                 # in the block's __init__
    self.log.warning("ignoring detections of %r", name, key="unknown receiver")
    ...
    def stop(self):
        self.log.summary()
        return True

Plain classes used by a block take the block's BlockLog (or make one with a name).
"""

import time

from gnuradio import gr


class BlockLog:
    """gr.logger of a block (its alias, looked up at the first message: GRC sets the alias after
    construction) or of a name; warnings rate-limited per key (default: the format string)."""

    def __init__(self, block_or_name, every_s=10.0, burst=3, clock=time.monotonic):
        self._source = block_or_name
        self._logger = None
        self.every_s = float(every_s)
        self.burst = int(burst)
        self._clock = clock
        self._warnings = {}   # key -> [count, not shown since the last shown, time last shown]

    @property
    def name(self):
        src = self._source
        if isinstance(src, str):
            return src
        try:
            return src.alias()
        except Exception:      # before gr.basic_block.__init__ ran
            return type(src).__name__

    @property
    def logger(self):
        if self._logger is None:
            self._logger = gr.logger(self.name)
        return self._logger

    @staticmethod
    def _text(fmt, args):
        return fmt % args if args else fmt

    def debug(self, fmt, *args):
        self.logger.debug(self._text(fmt, args))

    def info(self, fmt, *args):
        self.logger.info(self._text(fmt, args))

    def error(self, fmt, *args):
        self.logger.error(self._text(fmt, args))

    def warning(self, fmt, *args, key=None):
        """Logs fmt % args, unless this key's warning was shown `burst` times already and the
        last one less than every_s ago; returns whether it was shown."""
        now = self._clock()
        st = self._warnings.setdefault(fmt if key is None else key, [0, 0, -float("inf")])
        st[0] += 1
        if st[0] > self.burst and now - st[2] < self.every_s:
            st[1] += 1
            return False
        text = self._text(fmt, args)
        if st[1]:
            text += f" ({st[1]} more like it not shown)"
        elif st[0] == self.burst:
            text += f" (more like it: at most one every {self.every_s:g} s)"
        st[1], st[2] = 0, now
        self.logger.warn(text)
        return True

    def count(self, key):
        """How many times the warning of this key was raised (shown or not)."""
        return self._warnings.get(key, [0])[0]

    def summary(self):
        """One line per warning raised more than `burst` times: how many in all."""
        for key, (n, _, _) in self._warnings.items():
            if n > self.burst:
                self.logger.warn(f"{n} times in all: {key}")
