id: bistatic_direct_path_calibrator
label: Direct-Path Calibrator (ULA)
category: '[bistatic]'
flags: [python]

parameters:
- id: num_elements
  label: Elements
  dtype: int
  default: '4'
- id: spacing_m
  label: Spacing (m)
  dtype: real
  default: '0.081'
- id: carrier_hz
  label: Carrier (Hz)
  dtype: real
  default: '1.85e9'
- id: receiver_m
  label: Receiver [x, y] (m)
  dtype: raw
  default: '[0.0, 0.0]'
- id: axis_deg
  label: Array axis (deg)
  dtype: real
  default: '0.0'
- id: illuminator_m
  label: eNB [x, y] (m)
  dtype: raw
  default: '[100.0, 100.0]'
- id: hop_s
  label: Detector hop (s)
  dtype: real
  default: '0.05'
- id: window_s
  label: Detector window (s)
  dtype: real
  default: '0.5'
- id: enabled
  label: Calibration
  dtype: bool
  default: 'True'
  options: ['True', 'False']
  option_labels: ['On', 'Off (pass through)']

inputs:
- label: direct_path
  domain: message
  id: direct_path
  optional: true
- label: detections
  domain: message
  id: detections

outputs:
- label: detections
  domain: message
  id: detections

asserts:
- ${ spacing_m > 0 }
- ${ carrier_hz > 0 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.direct_path_calibrator(${num_elements}, ${spacing_m}, ${carrier_hz}, ${receiver_m}, ${axis_deg}, ${illuminator_m}, ${enabled}, ${hop_s}, ${window_s})

documentation: |-
  One receiver's array calibration from the direct path: connect its Multi-CIT Canceller's direct_path port and its CAF Detector's detections; connect the output to the Tracker.

  The eNB's direction from the receiver is known, so each element's complex gain (LO phase, cable, front end) follows from the canceller's direct-path coefficients; every snapshot is divided by it and each hop marked array_calibrated (True, or False while the calibration is not valid: the Tracker then down-weights that receiver's bearings). Not applied, and said once in the log, when the eNB is within 20 deg of the array's endfire. A retune is followed. Residual per element in the log.

  Detector hop and window: the CAF Detector's (they place each hop on the canceller's clock, also when the detector's time_s is rx_time).

  With fewer than 2 elements, or Off, the detections pass unchanged. Design and figures: docs/calibration.md.

file_format: 1
