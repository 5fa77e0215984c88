# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""One-line errors for the grcc-generated scripts of grc/ (imported by their Import block).

A generated script builds its variables and blocks in main() with no try around them, so a bad
value of a flowgraph parameter (`-m nonsense`, `-p nonsense`, a missing scenario, a USRP that
does not answer) would end in a constructor traceback. Importing this module installs a
sys.excepthook: when the program is a grcc-generated script (its __main__ defines
argument_parser and main), an uncaught ValueError (which RecordingError and ScenarioError are),
OSError or RuntimeError prints `PROG: error: MESSAGE` as argparse does and the script exits
with status 1. Anything else, and any other program that imports this (the GRC editor
evaluates the imports), keeps the usual traceback.
"""

import os
import sys

OPERATING_ERRORS = (ValueError, OSError, RuntimeError)


def _is_generated_script():
    main = sys.modules.get("__main__")
    return callable(getattr(main, "argument_parser", None)) and callable(getattr(main, "main", None))


def _hook(exc_type, exc, tb):
    if issubclass(exc_type, OPERATING_ERRORS) and _is_generated_script():
        prog = os.path.splitext(os.path.basename(sys.argv[0]))[0]
        sys.stderr.write(f"{prog}: error: {exc}\n")
    else:
        _hook.default(exc_type, exc, tb)


if sys.excepthook is not _hook:
    _hook.default = sys.excepthook
    sys.excepthook = _hook
