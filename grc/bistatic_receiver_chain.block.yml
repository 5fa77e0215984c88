id: bistatic_receiver_chain
label: Receiver Chain (SigMF replay)
category: '[bistatic]'
flags: [python]

parameters:
- id: recording
  label: Recording (.sigmf-meta)
  dtype: file_open
  default: ''
- id: receiver
  label: Receiver name
  dtype: string
  default: rx1
- id: canceller
  label: Canceller overrides
  dtype: raw
  default: '{}'
- id: detector
  label: Detector overrides
  dtype: raw
  default: '{}'

outputs:
- label: caf_db
  domain: stream
  dtype: float
  vlen: ${ 2*int(float(detector.get('max_doppler_hz', 200.0))*float(detector.get('window_s', 0.5))+1e-9)+1 }
- label: detections
  domain: message
  id: detections

asserts:
- ${ len(receiver) > 0 }
- ${ isinstance(canceller, dict) }
- ${ isinstance(detector, dict) }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.receiver_chain(${recording}, ${receiver}, ${canceller}, ${detector})

documentation: |-
  One receiver's processing on a SigMF recording, as the replay command runs it:
  SigMF source -> Multi-CIT canceller -> CAF detector.

  The recording holds 1 + M interleaved channels (channel 0 reference, 1..M surveillance
  elements, cf32_le or ci16_le); M and the sample rate come from its metadata, so one block
  serves any array size.

  Parameters
  - Recording: path of NAME.sigmf-meta.
  - Receiver name: carried in every detections message; the tracker routes by it.
  - Canceller overrides: dict of Multi-CIT canceller parameters (taps, cit_s, doppler_taps,
    regularization, estimation_decimation); unknown keys are ignored with a warning.
  - Detector overrides: dict of CAF detector parameters (window_s, hop_s, max_doppler_hz,
    delay_bins, gamma, cfar_cells, guard_cells, min_doppler_hz).

  Outputs
  - caf_db: |R(f)| in dB, one vector of 2*floor(max_doppler_hz*window_s)+1 bins (spaced
    1/window_s, centred on 0 Hz) per hop: feed a QT GUI Time Raster Sink for the paper's
    time-Doppler spectrogram.
  - detections (message): the CAF detector's per-hop dict (see the CAF Detector block).

file_format: 1
