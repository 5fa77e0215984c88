# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""numpy's BLAS on one thread, for the module's small matrix products.

The tracker inverts 4x4 matrices and the simulator multiplies 7 x 12 by 12 x 65536 blocks;
OpenBLAS's worker threads only compete with the flowgraph's (every block has its own thread)
for the cores: a 4x4 `np.linalg.inv` took 1.8 ms with them instead of 63 us (measured on 2
busy cores). `OPENBLAS_NUM_THREADS` works only before numpy loads, which a flowgraph or
`python3 -m gnuradio.bistatic.cli` has already done: this sets the count in the loaded library.
"""

import ctypes
import os

_done = None


def _loaded_openblas():
    """Paths of the OpenBLAS libraries this process has loaded (numpy's, whatever its name)."""
    try:
        with open("/proc/self/maps") as f:
            paths = {line.split()[-1] for line in f if "openblas" in line.lower()}
    except OSError:
        paths = set()
    return sorted(p for p in paths if p.startswith("/")) + ["libopenblas.so.0"]


def single_threaded_blas():
    """Run OpenBLAS on one thread unless the user chose a count (returns True when it is one).

    An explicit OPENBLAS_NUM_THREADS (or OMP_NUM_THREADS) is left as the user set it.
    Idempotent and cheap after the first call.
    """
    global _done
    if _done is not None:
        return _done
    import numpy  # noqa: F401  (the library to set is the one numpy loaded)
    chosen = os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS")
    if chosen:
        _done = chosen.strip() == "1"
        return _done
    _done = False
    for name in _loaded_openblas():
        try:
            lib = ctypes.CDLL(name)
        except OSError:
            continue
        for symbol in ("openblas_set_num_threads", "openblas_set_num_threads64_"):
            fn = getattr(lib, symbol, None)
            if fn is not None:
                fn(1)
                _done = True
        if _done:
            break
    return _done
