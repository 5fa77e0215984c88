id: bistatic_track_plot
label: Track Plot (Qt GUI)
category: '[bistatic]'
flags: [python]

parameters:
- id: receivers
  label: Receivers
  dtype: raw
  default: '["rx1", "rx2"]'
- id: truth
  label: Truth overlay (preset)
  dtype: string
  default: ''
  options: ['', u-shape, triangle]
  option_labels: [None, U-shape, Triangle]
- id: update_hz
  label: Redraw rate (Hz)
  dtype: real
  default: '4.0'
  hide: part
- id: history_s
  label: Doppler history (s)
  dtype: real
  default: '60.0'
  hide: part
- id: title
  label: Title
  dtype: string
  default: ''
  hide: ${ ('none' if title else 'part') }
- id: gui_hint
  label: GUI Hint
  dtype: gui_hint
  hide: part

inputs:
- label: detections
  domain: message
  id: detections
  optional: true
- label: track
  domain: message
  id: track
  optional: true

asserts:
- ${ receivers is None or isinstance(receivers, str) or len(receivers) >= 1 }
- ${ truth in ('', 'u-shape', 'triangle') }
- ${ 0 < update_hz <= 50 }
- ${ history_s > 0 }

templates:
  imports: from gnuradio import bistatic
  make: |-
    <%
        win = 'self._%s_win' % id
    %>\
    bistatic.track_plot(${receivers}, ${truth}, ${update_hz}, ${history_s}, ${title})
    ${win} = self.${id}.qwidget()
    ${gui_hint() % win}

documentation: |-
  Live plot of the tracker (Qt GUI, matplotlib): a QWidget placed by the GUI hint.

  Left panel: bistatic Doppler (Hz) versus time (s) per receiver: every detection of
  the CAF detectors (dots), the baseline (baseline_doppler_hz: the highest CAF peak of
  each hop, thin line) and the proposed Doppler (the tracker rows' doppler_<rx>_hz,
  the value the tracker used after gap-filling and smoothing, thick line). The last
  history_s seconds are shown; the time axis moves on in steps of history_s / 6.
  Right panel: the track x/y (m) with its latest point, the receivers (triangles, when
  Receivers are dicts) and, with a truth preset, the simulator's trajectory (dashed)
  and the true position at the track's latest time (grey dot); a long track is drawn
  thinned to 2000 points. Updates redraw only the data (blitting): a redraw costs the
  same however long the run.

  Inputs (messages)
    detections: the CAF detectors' detection dicts (connect every receiver here;
      decoded with gnuradio.bistatic.detection.from_pmt; invalid hops and the eos
      marker are counted, not drawn).
    track: the tracker's rows (a PMT vector of row dicts, see track_sink.py). A batch
      starting at or before rows already shown replaces them from there (offline
      trackers publish the smoothed track at the end).

  Parameters
    Receivers: receiver names, or the tracker's receiver dicts (then their positions
      are drawn), or the path of a scenario YAML (its receivers), or None (receivers
      appear as their messages arrive).
    Truth overlay: '' (none) or a scene source preset, u-shape or triangle.
    Redraw rate (Hz): the GUI thread's timer; the message handlers only append to
      buffers under a lock, so drawing never blocks the flowgraph. 4 Hz by default.
    Doppler history (s): time span of the Doppler panel.
    Title: figure title.

  The GUI hint can be used to position the widget within the application. The hint is
  of the form [tab_id@tab_index]: [row, col, row_span, col_span]. Both the tab
  specification and the grid position are optional.

file_format: 1
