id: bistatic_receiver_chains
label: Receiver Chains (scenario replay)
category: '[bistatic]'
flags: [python]

parameters:
- id: scenario
  label: Scenario (.yml)
  dtype: file_open
  default: scenario.yml
- id: raster_dir
  label: Raster folder (optional)
  dtype: string
  default: ''
- id: calibrate
  label: Array calibration
  dtype: bool
  default: 'True'
  options: ['True', 'False']
  option_labels: ['On (from the direct path)', 'Off']

outputs:
- label: detections
  domain: message
  id: detections

templates:
  imports: from gnuradio import bistatic
  make: bistatic.receiver_chains(${scenario}, ${raster_dir}, ${calibrate})

documentation: |-
  Every receiver of a scenario, as `gr-bistatic track` runs them: one Receiver Chain (SigMF recording -> Multi-CIT canceller -> CAF detector) per receiver, however many the scenario has, all their detections on one message port.

  Parameters
  - Scenario: path of the scenario YAML (read when the flowgraph starts).
  - Raster folder: if set, each receiver's |R(f)| dB raster goes to <folder>/<receiver>_caf_db.f32 (see Receiver Chain).
  - Array calibration: each array calibrated from its direct path (see Receiver Chain); Off for the snapshots as recorded.

  Output
  - detections (message): every receiver's per-hop dicts (see the CAF Detector block); connect it to the Tracker, whose Hop "None" then takes these detectors' hop from the same scenario.

file_format: 1
