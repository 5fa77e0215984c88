# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later

include(GrPython)
if(NOT PYTHONINTERP_FOUND)
    return()
endif()

add_subdirectory(bindings)

# Every module of the package is installed; QA files are tests, not installed.
file(GLOB bistatic_py_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *.py)
list(FILTER bistatic_py_files EXCLUDE REGEX "^qa_")
GR_PYTHON_INSTALL(
    FILES ${bistatic_py_files}
    DESTINATION ${GR_PYTHON_DIR}/gnuradio/bistatic
)
file(GLOB bistatic_tracking_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS tracking/*.py)
GR_PYTHON_INSTALL(
    FILES ${bistatic_tracking_files}
    DESTINATION ${GR_PYTHON_DIR}/gnuradio/bistatic/tracking
)
# the module's version, defined once in the top CMakeLists.txt (`gr-bistatic --version`)
configure_file(_version.py.in ${CMAKE_CURRENT_BINARY_DIR}/_version.py @ONLY)
configure_file(_version.py.in ${PROJECT_BINARY_DIR}/test_modules/gnuradio/bistatic/_version.py @ONLY)
GR_PYTHON_INSTALL(FILES ${CMAKE_CURRENT_BINARY_DIR}/_version.py
                  DESTINATION ${GR_PYTHON_DIR}/gnuradio/bistatic)
# GR_PYTHON_INSTALL leaves legacy foo.pyc beside foo.py, which Python 3 never reads: without a
# __pycache__ (users cannot write one under /usr/local) every run compiles the package again,
# ~50 ms of each `gr-bistatic track`
install(CODE "execute_process(COMMAND ${PYTHON_EXECUTABLE} -m compileall -q
    \"\$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/${GR_PYTHON_DIR}/gnuradio/bistatic\")")

include(GrTest)
set(GR_TEST_TARGET_DEPS gnuradio-bistatic)

# the modules that moved into tracking/ must not linger in an older build tree
set(bistatic_moved_modules tracker.py gapfill.py doppler_kalman.py aoa.py)
list(TRANSFORM bistatic_moved_modules PREPEND ${PROJECT_BINARY_DIR}/test_modules/gnuradio/bistatic/)
add_custom_target(
  copy_module_for_tests ALL
  COMMAND ${CMAKE_COMMAND} -E rm -f ${bistatic_moved_modules}
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}
          ${PROJECT_BINARY_DIR}/test_modules/gnuradio/bistatic/
)

file(GLOB bistatic_qa_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS qa_*.py)
# the tests' synthetic detections: imported by them, not a test itself
list(REMOVE_ITEM bistatic_qa_files qa_fixtures.py)
set(GR_TEST_ENVIRONS "BISTATIC_SHARED_DIR=${BISTATIC_SHARED_DIR}")
# a file whose tests need the real LTE captures runs as two tests, the second with only those
# (testing.py): each shows as Skipped when all its tests were skipped (exit 77)
foreach(qa_file ${bistatic_qa_files})
    get_filename_component(qa_name ${qa_file} NAME_WE)
    GR_ADD_TEST(${qa_name} ${PYTHON_EXECUTABLE} -B ${CMAKE_CURRENT_SOURCE_DIR}/${qa_file})
    file(STRINGS ${qa_file} _marks REGEX "@needs_shared_data")
    if(_marks)
        GR_ADD_TEST(${qa_name}_shared_data ${PYTHON_EXECUTABLE} -B
                    ${CMAKE_CURRENT_SOURCE_DIR}/${qa_file} --shared-data)
        set_tests_properties(${qa_name} ${qa_name}_shared_data PROPERTIES SKIP_RETURN_CODE 77)
    endif()
endforeach()
