id: bistatic_track_sink
label: Track Sink (CSV)
category: '[bistatic]'
flags: [python]

parameters:
- id: filename
  label: File
  dtype: file_save
  default: track.csv
- id: receivers
  label: Receivers (names or configuration)
  dtype: raw
  default: '["rx1", "rx2"]'

inputs:
- label: track
  domain: message
  id: track
  optional: true

outputs:
- label: track
  domain: message
  id: track
  optional: true

asserts:
- ${ receivers is None or hasattr(receivers, 'names') or len(receivers) >= 1 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.track_sink(${filename}, ${receivers})

documentation: |-
  Writes the tracker's rows to a CSV file and republishes them unchanged on "track".

  CSV header: time_s,x_m,y_m,vx_mps,vy_mps,doppler_<name>_hz (one per receiver, in the order given),flags (flags joined by "|"). Each message (a batch of rows) is validated (finite numbers, exactly these receivers), written and flushed, so nothing computed is lost if the run is interrupted; an invalid batch is rejected with a warning and not republished.

  receivers: the resolved configuration (bistatic.resolve_config(scenario_path)) or a list of receiver names. filename: output path ("" : no file, only republish).

  Input/output "track": a PMT vector of row dicts (time_s, x_m, y_m, vx_mps, vy_mps: double; doppler_hz: dict symbol -> double; flags: symbol), or a single row dict.

file_format: 1
