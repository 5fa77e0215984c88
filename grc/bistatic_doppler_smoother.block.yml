id: bistatic_doppler_smoother
label: Doppler Smoother (Kalman)
category: '[bistatic]'
flags: [python]

parameters:
- id: sigma_hz
  label: Measurement sigma (Hz)
  dtype: real
  default: '0.5'
- id: accel_sigma_hz_per_s2
  label: Doppler accel. sigma (Hz/s^2)
  dtype: real
  default: '100.0'
- id: lag_hops
  label: Fixed lag (hops)
  dtype: int
  default: '0'

inputs:
- label: doppler
  domain: message
  id: doppler
  optional: true

outputs:
- label: doppler
  domain: message
  id: doppler
  optional: true

asserts:
- ${ sigma_hz > 0 }
- ${ accel_sigma_hz_per_s2 > 0 }
- ${ lag_hops >= 0 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.doppler_smoother(${sigma_hz}, ${accel_sigma_hz_per_s2}, ${lag_hops})

documentation: |-
  Kalman filter (filterpy) on [f, f_dot] of one receiver's gap-filled Doppler; with lag_hops > 0 a fixed-lag RTS smoother (output delayed by lag_hops hops).

  R: sigma_hz (Hz); the CAF resolution is 2 Hz (0.5 s window), a refined peak is within +-1 Hz: 2/sqrt(12) = 0.58 Hz, default 0.5 Hz. Q: white Doppler acceleration of accel_sigma_hz_per_s2 (Hz/s^2): a drone's ~5 m/s^2 turn times 2/lambda (12.3 Hz per m/s) ~ 60 Hz/s^2, default 100 with margin. Interpolated hops get 4x R, extrapolated 20x R.

  Input and output "doppler": the hop PMT dict of Doppler Gap-Fill (receiver, time_s, hop_index, doppler_hz, flags, count, magnitude, snapshot); the output's doppler_hz is the smoothed estimate and its flags gain "smoothed".

file_format: 1
