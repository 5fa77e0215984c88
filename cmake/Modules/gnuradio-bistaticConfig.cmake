find_package(PkgConfig)

PKG_CHECK_MODULES(PC_GR_BISTATIC gnuradio-bistatic)

FIND_PATH(
    GR_BISTATIC_INCLUDE_DIRS
    NAMES gnuradio/bistatic/api.h
    HINTS $ENV{BISTATIC_DIR}/include
        ${PC_BISTATIC_INCLUDEDIR}
    PATHS ${CMAKE_INSTALL_PREFIX}/include
          /usr/local/include
          /usr/include
)

FIND_LIBRARY(
    GR_BISTATIC_LIBRARIES
    NAMES gnuradio-bistatic
    HINTS $ENV{BISTATIC_DIR}/lib
        ${PC_BISTATIC_LIBDIR}
    PATHS ${CMAKE_INSTALL_PREFIX}/lib
          ${CMAKE_INSTALL_PREFIX}/lib64
          /usr/local/lib
          /usr/local/lib64
          /usr/lib
          /usr/lib64
          )

include("${CMAKE_CURRENT_LIST_DIR}/gnuradio-bistaticTarget.cmake")

INCLUDE(FindPackageHandleStandardArgs)
FIND_PACKAGE_HANDLE_STANDARD_ARGS(GR_BISTATIC DEFAULT_MSG GR_BISTATIC_LIBRARIES GR_BISTATIC_INCLUDE_DIRS)
MARK_AS_ADVANCED(GR_BISTATIC_LIBRARIES GR_BISTATIC_INCLUDE_DIRS)
