# Programs that use the system. `mdc` is the offline CLI over core; each subcommand is one
# file in clients/mdc/ that registers itself (see clients/mdc/cmd.h).
# Its option tables are clients/common/opts.c, compiled in (the rest of common/ needs the
# network libraries, which mdc does not).
mdc_glob_sources(MDC_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mdc)
add_executable(mdc ${MDC_CLI_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/common/opts.c)
target_include_directories(mdc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(mdc PRIVATE mdc_core Threads::Threads m)
# `mdc info` finds the default model in the source tree when run from this build folder
# (clients/mdc/cmd_info.c); an installed mdc looks beside itself instead.
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/mdc/cmd_info.c APPEND PROPERTY COMPILE_DEFINITIONS
             "MDC_BUILD_CLIENTS_DIR=\"${CMAKE_CURRENT_BINARY_DIR}\""
             "MDC_SOURCE_DIR=\"${CMAKE_SOURCE_DIR}\"")
install(TARGETS mdc RUNTIME DESTINATION bin)

# WebSocket clients (load generator, streaming CLI) live in their own folders and share
# clients/common/ (the WebSocket client core, option tables, --server, clip loading).
if(MDC_BUILD_SERVER AND TARGET mdc_proto)
    mdc_glob_sources(common_srcs ${CMAKE_CURRENT_SOURCE_DIR}/common)
    add_library(mdc_client_common STATIC ${common_srcs})
    target_include_directories(mdc_client_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
    target_link_libraries(mdc_client_common PUBLIC mdc_proto mdc_core PkgConfig::LWS PkgConfig::UV
                          m)
endif()
foreach(tool mdc-load mdc-stream)
    mdc_glob_sources(srcs ${CMAKE_CURRENT_SOURCE_DIR}/${tool})
    if(srcs AND MDC_BUILD_SERVER AND TARGET mdc_proto)
        add_executable(${tool} ${srcs})
        target_link_libraries(${tool} PRIVATE mdc_client_common mdc_proto mdc_core PkgConfig::LWS
                              PkgConfig::UV PkgConfig::CJSON Threads::Threads m)
        install(TARGETS ${tool} RUNTIME DESTINATION bin)
    endif()
endforeach()
