# Tests mirror the tree: tests/unit/<dir>/<name>.c tests <dir>/<name>.c. Every .c file in a
# test folder becomes one executable and one ctest test. Labels:
#   unit         tests/unit/**        fast, no network
#   integration  tests/integration/*  start mdcd on a loopback port
#   slow         any file whose name ends in _slow.c (excluded from the default run)
# A test exits 77 to report "skipped" when nothing in it could run (for example when
# ../shared/data is absent); one that ran some cases prints "skipped N of M cases: ..." for the
# others (tests/testutil.h, tests/cli/lib/skips.sh), which scripts/test.sh's report collects.
get_filename_component(MDC_SHARED_DIR_DEFAULT ${CMAKE_SOURCE_DIR}/../shared ABSOLUTE)
set(MDC_SHARED_DIR ${MDC_SHARED_DIR_DEFAULT} CACHE PATH "Folder holding shared data and reference")

set(MDC_TEST_ENV
    "MDC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
    "MDC_SHARED_DIR=${MDC_SHARED_DIR}"
    "MDC_BUILD_DIR=${CMAKE_BINARY_DIR}"
    "OPENBLAS_NUM_THREADS=1")

function(mdc_add_tests dir label)
    set(libs ${ARGN})
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.c)
    string(REPLACE "/" "_" prefix ${dir})
    foreach(src ${srcs})
        get_filename_component(name ${src} NAME_WE)
        set(exe test_${prefix}_${name})
        add_executable(${exe} ${src})
        target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
        target_link_libraries(${exe} PRIVATE ${libs} Threads::Threads m)
        set(labels ${label})
        if(name MATCHES "_slow$")
            list(APPEND labels slow)
        endif()
        add_test(NAME ${dir}/${name} COMMAND ${exe})
        set_tests_properties(${dir}/${name} PROPERTIES LABELS "${labels}" SKIP_RETURN_CODE 77
                             TIMEOUT 600 ENVIRONMENT "${MDC_TEST_ENV}")
    endforeach()
endfunction()

mdc_add_tests(unit/core unit mdc_core)
if(TARGET mdc_proto)
    mdc_add_tests(unit/proto unit mdc_proto mdc_core)
endif()
if(TARGET mdcd)
    mdc_add_tests(unit/server unit mdc_proto mdc_core PkgConfig::LWS PkgConfig::UV
                  PkgConfig::CJSON)
    mdc_add_tests(integration integration mdc_proto mdc_core PkgConfig::LWS PkgConfig::UV
                  PkgConfig::CJSON)
endif()

# CLI tests are shell scripts: tests/cli/<name>.sh, run with the built binaries on PATH.
file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(script ${cli_tests})
    get_filename_component(name ${script} NAME_WE)
    set(labels cli)
    if(name MATCHES "_slow$")
        list(APPEND labels slow)
    endif()
    add_test(NAME cli/${name} COMMAND bash ${script})
    set_tests_properties(cli/${name} PROPERTIES LABELS "${labels}" SKIP_RETURN_CODE 77
                         TIMEOUT 900 ENVIRONMENT
                         "${MDC_TEST_ENV};PATH=${CMAKE_BINARY_DIR}/clients:${CMAKE_BINARY_DIR}/server:$ENV{PATH}")
endforeach()
