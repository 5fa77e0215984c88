id: bistatic_receiver_chain
label: Receiver Chain (scenario replay)
category: '[bistatic]'
flags: [python]

parameters:
- id: scenario
  label: Scenario (.yml)
  dtype: file_open
  default: scenario.yml
- id: receiver
  label: Receiver (name or index)
  dtype: raw
  default: '0'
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

asserts:
- ${ isinstance(receiver, (int, str)) }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.receiver_chain(${scenario}, ${receiver}, ${raster_dir}, ${calibrate})

documentation: |-
  One receiver of a scenario, as `gr-bistatic track` runs it: its SigMF recording ->
  Multi-CIT canceller -> CAF detector.

  The recording holds 1 + M interleaved channels (channel 0 reference, 1..M surveillance
  elements, cf32_le or ci16_le); M and the sample rate come from it, so one block serves any
  array size. ci16_le samples stay complex int16 into the canceller (its int16 input: half the
  memory for the 0.5 s it holds, no conversion in the source). The scenario's processing section overrides block parameters:
  processing: {multicit_canceller: {taps, cit_s, doppler_taps, regularization,
  estimation_decimation, lead_taps}, caf_detector: {window_s, hop_s, max_doppler_hz,
  delay_bins, gamma, cfar_cells, guard_cells, min_doppler_hz}, direct_path_calibrator:
  {min_angle_from_axis_deg, window_sub_cits, max_misfit, ... (DirectPathCalibrator's)}}; unknown keys are ignored with
  a warning. The recording is played to a whole number of hops and ends with the "eos" tag,
  so the detector's last message tells the tracker this receiver is done.

  Parameters
  - Scenario: path of the scenario YAML (read when the flowgraph starts).
  - Receiver: its name, or its index in the scenario's receiver list.
  - Raster folder: if set, |R(f)| in dB is written to <folder>/<receiver>_caf_db.f32 as
    float32 vectors of
    2*floor(max_doppler_hz*window_s)+1 bins (spaced 1/window_s, centred on 0 Hz), one per hop.
  - Array calibration: with 2 or more elements, a Direct-Path Calibrator between the
    canceller and the detections divides every snapshot by the element gains estimated from
    the direct path (the eNB's position is in the scenario) and marks each hop
    array_calibrated (docs/calibration.md). Off: the snapshots as recorded.

  Output
  - detections (message): the CAF detector's per-hop dict (see the CAF Detector block).

  For a live graph or a GUI, wire the source, canceller and detector yourself (see
  bistatic_simulation_gui.grc).

file_format: 1
