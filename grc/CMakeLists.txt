# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later

file(GLOB bistatic_block_yml CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bistatic_*.block.yml)
install(FILES ${bistatic_block_yml} DESTINATION share/gnuradio/grc/blocks)

# the flowgraphs (replay, simulation GUI, live USRP) are examples for users to open in GRC
file(GLOB bistatic_flowgraphs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.grc)
install(FILES ${bistatic_flowgraphs} DESTINATION ${GR_PKG_DATA_DIR}/examples)
