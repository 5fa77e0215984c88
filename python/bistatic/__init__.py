# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""gr-bistatic: passive bistatic Doppler tracking of drones with LTE illuminators."""

# The compiled blocks (multicit_canceller, caf_detector); an import error here
# means the module was not built or installed: let it surface.
from .bistatic_python import *  # noqa: F401,F403

# Python blocks are imported here as they are added (see grc/ for their yml).
