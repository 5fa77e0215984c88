# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Everything between the detector's messages and the track rows, one module per stage:

records (the typed records passed between the stages), links (receivers as bistatic links,
velocity from Doppler), integration (position from Doppler), gapfill (one Doppler per hop),
doppler_kalman (Doppler smoothing), aoa (angle of arrival, triangulation), start (known start,
or AoA with the mirror resolved), fusion (the EKF), methods (paper, baseline, aoa, fusion),
engine (the Tracker: hops on a common grid, the start, the method), blocks (the tracker GR
block). docs/tracking.md explains the methods; docs/layout.md maps the data path.
"""
