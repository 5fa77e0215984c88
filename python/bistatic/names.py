# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The names the CLI, the demo, the report and the blocks share (no imports: the CLI reads
them before it loads anything heavy)."""

# tracking methods, the default first (tracking/methods.py)
METHODS = ("fusion", "paper", "baseline", "aoa")
# where a track starts: the scenario's known position, or triangulated from AoA
STARTS = ("scenario", "aoa")
# the simulator's preset flights (scene.preset_trajectory)
PRESETS = ("u-shape", "triangle")
