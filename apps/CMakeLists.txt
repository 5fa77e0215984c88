# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
include(GrPython)

# the command-line entry point lives at the repository root (./gr-bistatic from a checkout)
GR_PYTHON_INSTALL(
    PROGRAMS ${PROJECT_SOURCE_DIR}/gr-bistatic
    DESTINATION bin
)
