id: bistatic_aoa_estimator
label: AoA Estimator (ULA)
category: '[bistatic]'
flags: [python]

parameters:
- id: num_elements
  label: Elements
  dtype: int
  default: '8'
- id: spacing_m
  label: Spacing (m)
  dtype: real
  default: '0.081'
- id: axis_deg
  label: Array axis (deg)
  dtype: real
  default: '0.0'
- id: carrier_hz
  label: Carrier (Hz)
  dtype: real
  default: '1.85e9'
- id: method
  label: Method
  dtype: enum
  options: ['"beamscan"', '"music"']
  option_labels: [Beamscan, MUSIC]
  default: '"beamscan"'

inputs:
- label: doppler
  domain: message
  id: doppler
  optional: true

outputs:
- label: aoa
  domain: message
  id: aoa
  optional: true

asserts:
- ${ num_elements >= 2 }
- ${ spacing_m > 0 }
- ${ carrier_hz > 0 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.aoa_estimator(${num_elements}, ${spacing_m}, ${axis_deg}, ${carrier_hz}, ${method})

documentation: |-
  Angle of arrival of the chosen detection of each hop from its surveillance-array snapshot (uniform linear array: element m at the receiver + m * spacing_m * (cos, sin)(axis_deg), carrier_hz sets the wavelength).

  Beamscan maximises |a(theta)^H x|^2 (maximum likelihood for one snapshot and one target); MUSIC uses the forward-backward averaged covariance and a one-source noise subspace. Coarse 0.5 deg grid, then a bounded refinement.

  A ULA only sees the angle from its axis: aoa_deg is in [0, 180]; the bearing is axis_deg + aoa_deg or axis_deg - aoa_deg (mirror ambiguity, resolved by the tracker with both receivers' Doppler).

  Input "doppler": the hop PMT dict of Doppler Gap-Fill. Output "aoa": the same dict with aoa_deg (double, deg from the axis in [0, 180]; NaN when the hop has no usable snapshot).

file_format: 1
