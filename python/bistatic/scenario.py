# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The scenario file (YAML): receivers, their recordings, the target's start.

    receivers:
      - name: rx1
        recording: rx1.sigmf-meta          # relative to this file
        position_m: [0.0, 0.0]
        illuminator_m: [-140.0, 145.0]
        array: {spacing_m: 0.081, axis_deg: 0.0}   # optional num_elements checked
    target:
      initial_position_m: [-12.0, 22.0]    # optional
      initial_position_sigma_m: 0.05       # optional: how well that start is known (1 sigma)
    processing: {}                         # optional block parameter overrides

Read liberally (optional sections may be absent, unknown keys are warned
about, relative paths resolve against the file's folder); written strictly.
read_scenario() opens every recording's metadata and returns the receiver
configuration list of the trackers: carrier_hz from captures[0]
core:frequency, num_elements = num_channels - 1.
"""

from dataclasses import dataclass, field
import os
import warnings

import numpy as np
import yaml

from .sigmf_io import RecordingError, SigmfRecording, recording_paths

_TOP_KEYS = {"receivers", "target", "processing"}
_RX_KEYS = {"name", "recording", "position_m", "illuminator_m", "array"}
_ARRAY_KEYS = {"spacing_m", "axis_deg", "num_elements"}
_TARGET_KEYS = {"initial_position_m", "initial_position_sigma_m"}
# a surveyed take-off point: a few cm
DEFAULT_INITIAL_POSITION_SIGMA_M = 0.05


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is one line and names the file."""


@dataclass
class Scenario:
    path: str
    receivers: list                    # receiver configuration dicts (the trackers' format)
    recordings: list                   # absolute recording paths, one per receiver
    initial_position_m: list = None
    initial_position_sigma_m: float = DEFAULT_INITIAL_POSITION_SIGMA_M
    processing: dict = field(default_factory=dict)
    sample_rate_hz: float = None


def _sigma(path, v):
    try:
        sigma = float(v)
    except (TypeError, ValueError):
        sigma = float("nan")
    if not (sigma > 0 and np.isfinite(sigma)):
        raise ScenarioError(f"{path}: target initial_position_sigma_m must be a positive number "
                            f"of metres, got {v!r}")
    return sigma


def _point(path, where, v):
    try:
        a = np.asarray(v, float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ScenarioError(f"{path}: {where} must be [x, y] in metres, got {v!r}")
    return [float(a[0]), float(a[1])]


def warn_unknown_keys(path, where, d, known):
    """A reader's warning for each key of d not in known (where: the section, "a.b.")."""
    for k in d:
        if k not in known:
            warnings.warn(f"{path}: unknown key {where}{k!r} ignored")


def load_yaml_mapping(path, what, hint=""):
    """The YAML mapping in a file ({} for an empty file); ScenarioError, one line naming the
    file, when it cannot be read or is not a mapping. what: "scenario", "scene file"."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: {what} not found") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read {what} ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ScenarioError(f"{path}: a {what} must be a YAML mapping{hint}")
    return doc


def _same_file(a, b):
    """Whether two recording paths (either .sigmf-meta or .sigmf-data) name one recording."""
    a, b = (os.path.realpath(recording_paths(p)[1]) for p in (a, b))
    return a == b


def read_scenario(path, open_recordings=True):
    """Scenario from a YAML file; ScenarioError/RecordingError on bad input."""
    path = os.fspath(path)
    doc = load_yaml_mapping(path, "scenario file", " with 'receivers'")
    warn_unknown_keys(path, "", doc, _TOP_KEYS)
    rxs = doc.get("receivers")
    if not rxs:
        raise ScenarioError(f"{path}: no receivers (need at least two)")
    if not isinstance(rxs, list):
        raise ScenarioError(f"{path}: 'receivers' must be a list")
    if len(rxs) < 2:
        raise ScenarioError(f"{path}: only one receiver (need at least two)")
    base = os.path.dirname(os.path.abspath(path))
    receivers, recordings, names, rates, names_in_order = [], [], set(), [], []
    for i, r in enumerate(rxs):
        if not isinstance(r, dict):
            raise ScenarioError(f"{path}: receivers[{i}] must be a mapping")
        name = str(r.get("name", f"rx{i + 1}"))
        if name in names:
            raise ScenarioError(f"{path}: two receivers named {name!r}")
        names.add(name)
        warn_unknown_keys(path, f"receivers[{i}].", r, _RX_KEYS)
        for key in ("recording", "position_m", "illuminator_m"):
            if key not in r:
                raise ScenarioError(f"{path}: receiver {name}: missing {key}")
        pos = _point(path, f"receiver {name} position_m", r["position_m"])
        ill = _point(path, f"receiver {name} illuminator_m", r["illuminator_m"])
        if np.hypot(pos[0] - ill[0], pos[1] - ill[1]) < 1.0:
            raise ScenarioError(f"{path}: receiver {name}: illuminator at the receiver")
        rec_path = os.path.join(base, os.path.expanduser(str(r["recording"])))
        same = [n for n, p in zip(names_in_order, recordings) if _same_file(p, rec_path)]
        if same:  # a copy-and-paste slip: the receivers would track one signal twice
            raise ScenarioError(f"{path}: receivers {same[0]} and {name} name the same "
                                f"recording ({r['recording']})")
        names_in_order.append(name)
        arr = r.get("array")
        if arr is not None and not isinstance(arr, dict):
            raise ScenarioError(f"{path}: receiver {name}: array must be a mapping")
        if arr is not None:
            warn_unknown_keys(path, f"receivers[{i}].array.", arr, _ARRAY_KEYS)
        cfg = {"name": name, "position_m": pos, "illuminator_m": ill,
               "carrier_hz": None, "num_elements": None, "array": None}
        if open_recordings:
            rec = SigmfRecording(rec_path, min_channels=2)
            cfg["carrier_hz"] = rec.carrier_hz
            cfg["num_elements"] = M = rec.num_surveillance
            rates.append((rec.sample_rate_hz, name))
            if arr is not None and "num_elements" in arr and int(arr["num_elements"]) != M:
                raise ScenarioError(f"{path}: receiver {name}: array has {arr['num_elements']} elements "
                                    f"but {rec.meta_path} has {M} surveillance channels")
            if M > 1 and arr is None:
                raise ScenarioError(f"{path}: receiver {name}: {rec.meta_path} has {M} surveillance "
                                    f"channels but no array is given")
        if arr is not None:
            try:
                spacing = float(arr.get("spacing_m"))
                axis = float(arr.get("axis_deg", 0.0))
            except (TypeError, ValueError):
                raise ScenarioError(f"{path}: receiver {name}: array needs spacing_m (and axis_deg) "
                                    f"as numbers, got {arr!r}") from None
            if not spacing > 0:
                raise ScenarioError(f"{path}: receiver {name}: array spacing_m must be positive")
            if cfg["num_elements"] is None or cfg["num_elements"] > 1:
                cfg["array"] = {"spacing_m": spacing, "axis_deg": axis}
        receivers.append(cfg)
        recordings.append(rec_path)
    if rates and len({fs for fs, _ in rates}) > 1:
        detail = ", ".join(f"{n} {fs:g}" for fs, n in rates)
        raise ScenarioError(f"{path}: receivers have different sample rates ({detail} S/s)")
    target = doc.get("target") or {}
    if not isinstance(target, dict):
        raise ScenarioError(f"{path}: 'target' must be a mapping")
    warn_unknown_keys(path, "target.", target, _TARGET_KEYS)
    init = target.get("initial_position_m")
    if init is not None:
        init = _point(path, "target initial_position_m", init)
    sigma = target.get("initial_position_sigma_m", DEFAULT_INITIAL_POSITION_SIGMA_M)
    sigma = _sigma(path, sigma)
    proc = doc.get("processing") or {}
    if not isinstance(proc, dict):
        raise ScenarioError(f"{path}: 'processing' must be a mapping")
    return Scenario(path=path, receivers=receivers, recordings=recordings,
                    initial_position_m=init, initial_position_sigma_m=sigma,
                    processing=dict(proc),
                    sample_rate_hz=rates[0][0] if rates else None)


def write_scenario(path, receivers, initial_position_m=None, processing=None,
                   initial_position_sigma_m=None):
    """Write a scenario file. receivers: dicts with name, recording (a path as the caller
    names it: absolute or relative to the working directory; written relative to the YAML's
    folder, absolute when outside it), position_m, illuminator_m and array ({spacing_m,
    axis_deg} or None); initial_position_sigma_m is written when given (else readers take
    the default)."""
    path = os.fspath(path)
    if len(receivers) < 2:
        raise ValueError(f"a scenario needs at least two receivers, got {len(receivers)}")
    base = os.path.dirname(os.path.abspath(path))
    out = []
    for r in receivers:
        rec = os.path.abspath(os.fspath(r["recording"]))
        rel = os.path.relpath(rec, base)
        entry = {"name": str(r["name"]),
                 "recording": rel if not rel.startswith("..") else rec,
                 "position_m": _point(path, "position_m", r["position_m"]),
                 "illuminator_m": _point(path, "illuminator_m", r["illuminator_m"])}
        arr = r.get("array")
        if arr is not None:
            entry["array"] = {"spacing_m": float(arr["spacing_m"]), "axis_deg": float(arr["axis_deg"])}
            if r.get("num_elements"):
                entry["array"]["num_elements"] = int(r["num_elements"])
        out.append(entry)
    doc = {"receivers": out}
    if initial_position_m is not None:
        doc["target"] = {"initial_position_m": _point(path, "initial_position_m", initial_position_m)}
        if initial_position_sigma_m is not None:
            doc["target"]["initial_position_sigma_m"] = _sigma(path, initial_position_sigma_m)
    doc["processing"] = dict(processing or {})
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    os.makedirs(base, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("# gr-bistatic scenario: recordings are relative to this file\n")
        f.write(text)
    return path


__all__ = ["Scenario", "ScenarioError", "RecordingError", "read_scenario", "write_scenario"]
