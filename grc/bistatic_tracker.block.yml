id: bistatic_tracker
label: Bistatic Tracker
category: '[bistatic]'
flags: [python]

parameters:
- id: receivers
  label: Configuration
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
- ${ receivers is None or hasattr(receivers, 'receivers') or len(receivers) >= 2 }
- ${ method in ('fusion', 'paper', 'baseline', 'aoa') }
- ${ hop_s is None or hop_s > 0 }
- ${ initial_position_m is None or initial_position_m == 'scenario' or len(initial_position_m) == 2 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.tracker(${receivers}, ${method}, ${initial_position_m}, ${hop_s}, ${offline})

documentation: |-
  Drone trajectory from every receiver's detections: connect all CAF detectors to "detections" (routed by receiver name); batches of track rows come out on "track" (connect a Track Sink).

  Configuration: bistatic.resolve_config(scenario_path) (a variable), which gives the receivers, the detector's hop and the scenario's start and tracker overrides; or a list of receiver dicts. Hop: None takes the configuration's. Initial position: [x, y] m, 'scenario', or None (from AoA).

  Parameters and methods: the class docstrings of python/bistatic/tracking/blocks.py and engine.py; docs/tracking.md.
file_format: 1
