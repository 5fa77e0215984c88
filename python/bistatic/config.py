# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The resolved configuration: what every stage after the detectors needs, built once.

Whoever builds the flowgraph (replay.py, a GRC variable) calls :func:`resolve` with the
scenario and, when the receivers' chains exist, those chains: the detector's grid is then the
one it actually runs (its hop is rounded to whole samples), not the YAML's request. The
tracker, the track sink and the report take this object; none of them reads a scenario file.
"""

import os
from dataclasses import dataclass, field

from . import geometry
from .scenario import DEFAULT_INITIAL_POSITION_SIGMA_M

# blocks whose parameters a scenario's processing section may override
OVERRIDABLE = {
    "multicit_canceller": ("taps", "cit_s", "doppler_taps", "regularization",
                           "estimation_decimation", "lead_taps"),
    "caf_detector": ("window_s", "hop_s", "max_doppler_hz", "delay_bins", "gamma", "cfar_cells",
                     "guard_cells", "censor_cells", "min_doppler_hz"),
    # calibration.DirectPathCalibrator's (receiver_chain builds one per array)
    "direct_path_calibrator": ("window_sub_cits", "min_sub_cits", "step_sigma",
                               "step_min_relative", "min_coefficient_snr_db", "max_phase_std_deg",
                               "max_misfit", "expected_lag_samples", "max_lag_error_samples",
                               "min_angle_from_axis_deg", "min_correction_deg"),
}


@dataclass
class Receiver:
    """One receiver: name, element 0's position and its illuminator (m), carrier (Hz), number
    of surveillance elements, its ULA ({spacing_m, axis_deg} or None) and recording path."""

    name: str
    position_m: list
    illuminator_m: list
    carrier_hz: float
    num_elements: int = 1
    array: dict = None
    recording: str = None

    @property
    def array_centre_m(self):
        """Where the detector's non-coherent Doppler belongs (element 0 without an array)."""
        if self.array and self.num_elements > 1:
            return geometry.array_centre(self.position_m, self.num_elements,
                                         float(self.array["spacing_m"]),
                                         float(self.array.get("axis_deg", 0.0)))
        return geometry.array_centre(self.position_m, 1, 0.0, 0.0)

    def as_dict(self):
        """The trackers' receiver dict (tracking/links.py)."""
        return {"name": self.name, "position_m": list(self.position_m),
                "illuminator_m": list(self.illuminator_m), "carrier_hz": self.carrier_hz,
                "num_elements": self.num_elements, "array": self.array}


@dataclass
class DetectorGrid:
    """The CAF detector's actual grid: hop and window (s), Doppler bins and span (Hz), and
    its notch (|f| < min_doppler_hz is never detected)."""

    hop_s: float
    window_s: float
    doppler_bins: int
    max_doppler_hz: float
    min_doppler_hz: float


@dataclass
class ResolvedConfig:
    """Receivers, sample rate, the target's known start (or None) and its 1-sigma position
    uncertainty (m), the detector's grid, the scenario's per-block overrides
    ({block: {parameter: value}}) and the canceller's sub-CIT (s; the notch's shape the
    fusion models scales with it; None: the scenario does not set it, the canceller's
    default)."""

    path: str
    receivers: list
    sample_rate_hz: float = None
    initial_position_m: list = None
    initial_position_sigma_m: float = DEFAULT_INITIAL_POSITION_SIGMA_M
    detector: DetectorGrid = field(default_factory=lambda: default_detector_grid())
    overrides: dict = field(default_factory=dict)
    canceller_cit_s: float = None

    @property
    def names(self):
        return [r.name for r in self.receivers]


def detector_grid(det):
    """The grid of a constructed CAF detector (C++ block)."""
    return DetectorGrid(det.hop_s(), det.window_s(), det.doppler_bins(), det.max_doppler_hz(),
                        det.min_doppler_hz())


def default_detector_grid():
    """The grid of a CAF detector with its defaults (asked of the C++ block, where they are
    defined): the tracker's without a scenario."""
    from . import bistatic_python as cpp
    return detector_grid(cpp.caf_detector(1e6, 1))


def block_overrides(scenario, block_name, allowed, log):
    """A block's entries of the scenario's processing section; unknown keys warned and dropped."""
    overrides = dict((scenario.processing or {}).get(block_name) or {})
    for key in sorted(set(overrides) - set(allowed)):
        log.warning("%s: processing.%s: ignoring unknown parameter %r", scenario.path,
                    block_name, key)
        overrides.pop(key)
    return overrides


def _tracker_parameters():
    import inspect
    from .tracking.engine import Tracker
    return set(inspect.signature(Tracker.__init__).parameters) - {
        "self", "receivers", "method", "initial_position_m", "initial_position_sigma_m", "hop_s",
        "offline", "window_s", "notch_hz", "canceller_cit_s", "log"}


def resolve(scenario, chains=None, missing_ok=False):
    """The ResolvedConfig of a scenario (a path or scenario.Scenario); chains: the receivers'
    receiver_chain blocks, whose detectors give the grid (else the detector is built once,
    without a flowgraph, to read it). missing_ok: None for a path that does not exist (GRC
    evaluates its variables when it compiles a graph, before the scenario is given)."""
    import logging
    from .scenario import read_scenario
    log = logging.getLogger("gr-bistatic.config")
    if missing_ok and isinstance(scenario, (str, os.PathLike)) and not os.path.exists(scenario):
        return None
    scn = read_scenario(scenario) if isinstance(scenario, (str, os.PathLike)) else scenario
    receivers = [Receiver(r["name"], list(r["position_m"]), list(r["illuminator_m"]),
                          r["carrier_hz"], int(r["num_elements"] or 1), r["array"], rec)
                 for r, rec in zip(scn.receivers, scn.recordings)]
    # the chains warned about their blocks' unknown keys already
    quiet = logging.getLogger("gr-bistatic.config.quiet")
    quiet.disabled = True
    overrides = {b: block_overrides(scn, b, keys, quiet if chains else log)
                 for b, keys in OVERRIDABLE.items()}
    overrides["tracker"] = block_overrides(scn, "tracker", _tracker_parameters(), log)
    if chains:
        det = chains[0].detector
    else:
        from . import bistatic_python as cpp
        det = cpp.caf_detector(scn.sample_rate_hz or 2.5e6, receivers[0].num_elements,
                               receiver=receivers[0].name, **overrides["caf_detector"])
    grid = detector_grid(det)
    cit_s = (float(chains[0].canceller.cit_s()) if chains
             else overrides["multicit_canceller"].get("cit_s"))
    return ResolvedConfig(scn.path, receivers, scn.sample_rate_hz, scn.initial_position_m,
                          scn.initial_position_sigma_m, grid, overrides, cit_s)
