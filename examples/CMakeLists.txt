# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later

# The example flowgraphs are documentation: installed beside the module's docs.
file(GLOB bistatic_examples CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.grc)
install(FILES ${bistatic_examples} DESTINATION ${GR_PKG_DOC_DIR}/examples)
