# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""What the offline fusion keeps of every grid step until its RTS pass, held at a fixed size
whatever the recording's length: fixed-width float64 rows in chunks, the full chunks spilled to
an unnamed temporary file (removed when closed, or when the process ends however it ends).

A 10-minute two-receiver track is ~12000 steps: ~5.5 MB of EKF history and ~0.4 MB of rows on
disk instead of ~1 KB of Python objects per step in memory.
"""

import tempfile

import numpy as np

CHUNK_ROWS = 2048


class StepLog:
    """Fixed-width float64 rows, appended one at a time (the width is the first row's); the
    last chunk_rows at most in memory, the rest in a temporary file."""

    def __init__(self, chunk_rows=None):
        self.chunk_rows = int(chunk_rows or CHUNK_ROWS)
        self._buf = None
        self._n = 0           # rows in _buf
        self._spilled = 0     # rows in the file
        self._file = None

    def append(self, row):
        row = np.asarray(row, float)
        if self._buf is None:
            self._buf = np.empty((self.chunk_rows, row.size))
        self._buf[self._n] = row
        self._n += 1
        if self._n == self.chunk_rows:
            if self._file is None:
                self._file = tempfile.TemporaryFile(prefix="bistatic_steps_")
            self._file.seek(self._spilled * self._buf.shape[1] * 8)
            self._file.write(self._buf.tobytes())
            self._spilled += self._n
            self._n = 0

    def __len__(self):
        return self._spilled + self._n

    def _chunk(self, k):
        """Chunk k (rows [k chunk_rows, ...)) as a 2-D array."""
        w = self._buf.shape[1]
        if k * self.chunk_rows >= self._spilled:
            return self._buf[:self._n]
        self._file.seek(k * self.chunk_rows * w * 8)
        return np.fromfile(self._file, float, self.chunk_rows * w).reshape(-1, w)

    def num_chunks(self):
        return -(-len(self) // self.chunk_rows)

    def chunks_forward(self):
        for k in range(self.num_chunks()):
            yield self._chunk(k)

    def chunks_backward(self):
        """The chunks from the last to the first (what an RTS pass reads)."""
        for k in range(self.num_chunks() - 1, -1, -1):
            yield self._chunk(k)

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None
        self._buf, self._n, self._spilled = None, 0, 0


class SmoothedSteps:
    """The offline fusion's record: per step the EKF history (``hist``, the FusionEKF's) and
    the row's time, Doppler and flags; ``rows(rts_backward)`` runs the RTS pass chunk by chunk
    (its smoothed states spilled too) and yields (t, doppler_hz, flags, x_smoothed) in time
    order."""

    def __init__(self, chunk_rows=None):
        self.hist = StepLog(chunk_rows)
        self._rows = StepLog(chunk_rows)
        self._flag_ids = {}   # the few distinct flag lists, each stored once
        self._flags = []

    def append(self, t, doppler_hz, flags):
        key = tuple(flags)
        i = self._flag_ids.setdefault(key, len(self._flags))
        if i == len(self._flags):
            self._flags.append(list(key))
        self._rows.append(np.concatenate(([t], doppler_hz, [i])))

    def __len__(self):
        return len(self._rows)

    def rows(self, rts_backward):
        n = len(self._rows)
        if n == 0:
            return
        if len(self.hist) != n:
            raise RuntimeError(f"fusion record: {len(self.hist)} EKF steps for {n} rows")
        with tempfile.TemporaryFile(prefix="bistatic_smoothed_") as xs_file:
            end = n
            for xs in rts_backward(self.hist.chunks_backward()):
                end -= len(xs)
                xs_file.seek(end * 4 * 8)
                xs_file.write(np.ascontiguousarray(xs, float).tobytes())
            start = 0
            for chunk in self._rows.chunks_forward():
                xs_file.seek(start * 4 * 8)
                xs = np.fromfile(xs_file, float, len(chunk) * 4).reshape(-1, 4)
                start += len(chunk)
                for r, x in zip(chunk, xs):
                    yield float(r[0]), r[1:-1], list(self._flags[int(r[-1])]), x
        self.hist.close()
        self._rows.close()
