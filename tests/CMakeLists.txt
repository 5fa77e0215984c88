# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
# End-to-end and flowgraph tests: they use the module as ctest sees it (build tree) and the
# real LTE captures of ../shared/data.
include(GrTest)
set(GR_TEST_TARGET_DEPS gnuradio-bistatic)
set(GR_TEST_ENVIRONS
    "BISTATIC_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "BISTATIC_SHARED_DIR=${BISTATIC_SHARED_DIR}"
    "GRC_BLOCKS_PATH=${PROJECT_SOURCE_DIR}/grc"
    "QT_QPA_PLATFORM=offscreen")
file(GLOB bistatic_e2e_tests RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS test_*.py)
foreach(test_file ${bistatic_e2e_tests})
    get_filename_component(test_name ${test_file} NAME_WE)
    GR_ADD_TEST(${test_name} ${PYTHON_EXECUTABLE} -B ${CMAKE_CURRENT_SOURCE_DIR}/${test_file})
    # tests on the real LTE captures: a second test, Skipped without them (testing.py)
    file(STRINGS ${test_file} _marks REGEX "@needs_shared_data")
    if(_marks)
        GR_ADD_TEST(${test_name}_shared_data ${PYTHON_EXECUTABLE} -B
                    ${CMAKE_CURRENT_SOURCE_DIR}/${test_file} --shared-data)
        set_tests_properties(${test_name} ${test_name}_shared_data PROPERTIES SKIP_RETURN_CODE 77)
    endif()
endforeach()
