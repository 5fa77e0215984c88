id: bistatic_tracker
label: Bistatic Tracker
category: '[bistatic]'
flags: [python]

parameters:
- id: receivers
  label: Receivers
  dtype: raw
  default: '[{"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0], "carrier_hz": 1.85e9, "num_elements": 8, "array": {"spacing_m": 0.081, "axis_deg": 0.0}}, {"name": "rx2", "position_m": [40.0, 0.0], "illuminator_m": [230.0, -100.0], "carrier_hz": 1.87e9, "num_elements": 8, "array": {"spacing_m": 0.081, "axis_deg": 10.0}}]'
- id: method
  label: Method
  dtype: string
  options: [fusion, paper, baseline, aoa]
  option_labels: [Fusion EKF+RTS, Paper (gap-fill+Kalman+D^-1 f), Baseline (highest peak), AoA triangulation]
  default: fusion
- id: initial_position_m
  label: Initial position (m)
  dtype: raw
  default: None
- id: hop_s
  label: Hop (s, None = the detectors')
  dtype: raw
  default: None
- id: offline
  label: Offline (smooth at eos)
  dtype: bool
  default: 'True'
  options: ['True', 'False']
  option_labels: ['Yes', 'No']

inputs:
- label: detections
  domain: message
  id: detections
  optional: true

outputs:
- label: track
  domain: message
  id: track
  optional: true

asserts:
- ${ isinstance(receivers, str) or len(receivers) >= 2 }
- ${ method in ('fusion', 'paper', 'baseline', 'aoa') }
- ${ hop_s is None or hop_s > 0 }
- ${ initial_position_m is None or initial_position_m == 'scenario' or len(initial_position_m) == 2 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.tracker(${receivers}, ${method}, ${initial_position_m}, ${'bistatic.detector_hop_s(%s)' % receivers if str(hop_s) == 'None' else hop_s}, ${offline})

documentation: |-
  Drone trajectory from every receiver's detections (connect all CAF detectors to "detections"; messages are routed by their receiver name, unknown names are ignored with a warning and counted).

  receivers: the path of a scenario YAML (its receivers, its processing.tracker overrides; initial_position_m "scenario" then takes its start), or a list of dicts {"name", "position_m": [x, y] (m), "illuminator_m": [x, y] (m), "carrier_hz", "num_elements", "array": {"spacing_m", "axis_deg"} or None}. Refused (ValueError) with fewer than 2 receivers, two receivers at the same place, an illuminator at its receiver, all receivers and illuminators collinear, duplicate names.

  method: paper = per receiver gap-filling + Kalman/RTS, v = D^-1 f (least squares beyond 2 receivers) integrated from the start, velocities at their CAF window centres (trapezoid rule); baseline = the same with the highest CAF peak only; aoa = triangulation of both AoAs at every hop; fusion = EKF on [x, y, vx, vy] with every Doppler and every AoA (Huber-weighted, gated innovations) and RTS smoothing, which corrects a wrong start. A flowgraph parameter or variable passes through; another name is refused when the block is built (ValueError naming the four).

  initial_position_m: [x, y] at time 0, or None: triangulated from the AoA of the first seconds (needs 2 receivers with arrays); the ULA mirror ambiguity is resolved by the side pairing whose positions fit the Doppler-integrated track.

  hop_s (s): step of the common time grid the receivers' hops are interpolated onto; None = the CAF detectors' hop (the scenario's processing.caf_detector.hop_s when receivers is a scenario path, else the detector's default). offline: True = rows published (one batch) when every receiver sent its eos detections message, whole-record smoothing; False = rows published as they are ready, latency bounded by the gap-fill look-ahead (10 hops) + fixed lag (20 hops), plus 3 s at the start when AoA is used.

  Near-singular D (condition number > 25): velocity regularised toward the previous one, rows flagged singular_D. Time going backwards: the message is ignored and the receiver's next hop flagged. Output values are never NaN (flag nonfinite_held).

  Output "track": a PMT vector of row dicts (time_s, x_m, y_m, vx_mps, vy_mps: double; doppler_hz: dict receiver -> double; flags: symbol, "|" separated), see track_sink.py.

file_format: 1
