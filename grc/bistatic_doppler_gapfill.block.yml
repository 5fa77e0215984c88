id: bistatic_doppler_gapfill
label: Doppler Gap-Fill
category: '[bistatic]'
flags: [python]

parameters:
- id: receiver
  label: Receiver name
  dtype: string
  default: rx1
- id: alpha
  label: Alpha (weight of previous)
  dtype: real
  default: '0.5'
- id: gate_hz
  label: Gate (Hz)
  dtype: real
  default: '4.0'
- id: max_rate_hz_per_s
  label: Max Doppler rate (Hz/s)
  dtype: real
  default: '40.0'
- id: latency_hops
  label: Look-ahead (hops)
  dtype: int
  default: '10'
- id: reacquire_hops
  label: Re-acquire after (hops)
  dtype: int
  default: '10'

inputs:
- label: detections
  domain: message
  id: detections
  optional: true

outputs:
- label: doppler
  domain: message
  id: doppler
  optional: true

asserts:
- ${ 0.0 <= alpha <= 1.0 }
- ${ gate_hz > 0 }
- ${ max_rate_hz_per_s >= 0 }
- ${ latency_hops >= -1 }
- ${ reacquire_hops >= 1 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.doppler_gapfill(${receiver}, ${alpha}, ${gate_hz}, ${max_rate_hz_per_s}, ${latency_hops}, ${reacquire_hops})

documentation: |-
  One Doppler estimate per hop for one receiver, from the CAF detector's detection sets (the paper's Steps 1-3).

  Step 1: start at the first hop with exactly one detection. Step 2: one detection: take it; several (false alarms): alpha * previous + (1 - alpha) * sum_m p_m f_m with p_m = |R_m|^2 / sum |R|^2; none (miss, or an invalid hop): linear interpolation between the last estimate and the next hop with one detection. Beyond the paper: detections farther than the gate from the prediction (last estimate + recent slope) are rejected first; the gate widens by max_rate_hz_per_s per second without an estimate; lone gated detections that agree for reacquire_hops hops re-acquire the track.

  Input "detections": the detector's PMT dict (python/bistatic/detection.py). Messages of another receiver are ignored with a warning (empty name: accept all). Time going backwards: ignored, counted, the next hop flagged after_time_backwards.

  Output "doppler", one PMT dict per hop: receiver (symbol), time_s (double, CAF window centre), hop_index (uint64), doppler_hz (double), flags (symbol, comma separated: single, averaged, interpolated, extrapolated, gated, reacquired, before_start, invalid, after_time_backwards), count (long, detections in the hop), magnitude (double, |R| of the chosen detection), snapshot (c32vector, array snapshot of the chosen detection, empty for a miss).

  Parameters: alpha in [0, 1]; gate_hz (Hz, gate half-width one hop after an estimate); max_rate_hz_per_s (Hz/s); latency_hops: a miss waits at most this many hops for the next single detection, then is extrapolated and flagged (-1: unbounded, offline); reacquire_hops.

file_format: 1
