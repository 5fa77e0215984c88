# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""gr-bistatic: passive bistatic Doppler tracking of drones with LTE illuminators."""

# The compiled blocks (multicit_canceller, caf_detector); an import error here
# means the module was not built or installed: let it surface.
from .bistatic_python import *  # noqa: F401,F403

# Python blocks are imported here as they are added (see grc/ for their yml).
from .usrp_frontend import usrp_frontend  # noqa: F401
from .tracking.gapfill import doppler_gapfill, DopplerGapFiller  # noqa: E402,F401
from .tracking.doppler_kalman import doppler_smoother, DopplerKalman, DopplerSmoother  # noqa: E402,F401
from .tracking.aoa import aoa_estimator, AoaEstimator  # noqa: E402,F401
from .tracking.blocks import tracker  # noqa: E402,F401
from .tracking.engine import Tracker  # noqa: E402,F401
from .track_sink import track_sink, TrackRow  # noqa: E402,F401
from .sigmf_io import sigmf_source, sigmf_sink, SigmfRecording, SigmfWriter, RecordingError  # noqa: E402,F401
from .scene_source import scene_source  # noqa: E402,F401
from .scenario import ScenarioError, read_scenario, write_scenario  # noqa: E402,F401
from .receiver_chain import receiver_chain, receiver_chains  # noqa: E402,F401
from .calibration import direct_path_calibrator, DirectPathCalibrator  # noqa: E402,F401
from .config import resolve as resolve_config, ResolvedConfig  # noqa: E402,F401
from .track_plot import track_plot  # noqa: E402,F401
