# Copyright 2020 Free Software Foundation, Inc.
#
# This file is part of GNU Radio
#
# SPDX-License-Identifier: GPL-3.0-or-later
#

########################################################################
# Check if there is C++ code at all
########################################################################
if(NOT bistatic_sources)
    MESSAGE(STATUS "No C++ sources... skipping python bindings")
    return()
endif(NOT bistatic_sources)

########################################################################
# Check for pygccxml
########################################################################
GR_PYTHON_CHECK_MODULE_RAW(
    "pygccxml"
    "import pygccxml"
    PYGCCXML_FOUND
    )

include(GrPybind)

########################################################################
# Python Bindings
########################################################################

list(APPEND bistatic_python_files
    multicit_canceller_python.cc
    caf_detector_python.cc
    recording_source_python.cc
    echo_synth_python.cc python_bindings.cc)

GR_PYBIND_MAKE_OOT(bistatic
   ../../..
   gr::bistatic
   "${bistatic_python_files}")

# GR's macro copies the docstring templates into the build tree once: copy them again when one
# changes, or an existing build tree misses a new D(...) entry and the bindings fail to compile
file(GLOB bistatic_docstring_templates CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/docstrings/*_pydoc_template.h)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/docstring_status APPEND
                   DEPENDS ${bistatic_docstring_templates})

# copy bindings extension for use in QA test module
add_custom_command(TARGET bistatic_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:bistatic_python>
    ${PROJECT_BINARY_DIR}/test_modules/gnuradio/bistatic/
)

install(TARGETS bistatic_python DESTINATION ${GR_PYTHON_DIR}/gnuradio/bistatic COMPONENT pythonapi)
