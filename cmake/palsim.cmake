# Shared build settings, carried by an INTERFACE target instead of global flags.
add_library(palsim_build_flags INTERFACE)
target_compile_options(palsim_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wno-unused-parameter)
if(PALSIM_WERROR)
  target_compile_options(palsim_build_flags INTERFACE -Werror)
endif()

# palsim_add_library(NAME SOURCES a.cpp b.cpp PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One folder = one library target. Headers are included as "<folder>/<file>.h" from the repo root.
function(palsim_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE palsim_build_flags ${ARG_PRIVATE_DEPS})
endfunction()

# palsim_add_test(NAME SOURCES ... DEPS ...): one GoogleTest binary, its cases registered with ctest.
function(palsim_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE palsim_build_flags ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PALSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PALSIM_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/../shared/testdata"
    PALSIM_TEST_CACHE_DIR="${CMAKE_BINARY_DIR}/test_cache")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "PALSIM_BIN=${CMAKE_BINARY_DIR}/bin/palsim")
endfunction()
