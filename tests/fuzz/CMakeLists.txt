# libFuzzer targets (clang only). Not part of the default build. Two ways to build:
#   standalone:  CC=clang cmake -S tests/fuzz -B build-fuzz && cmake --build build-fuzz
#                mkdir -p /tmp/corpus && ./build-fuzz/proto_fuzz -dict=tests/fuzz/proto.dict \
#                    -max_total_time=60 /tmp/corpus tests/fuzz/corpus/proto
#                (new inputs go to the first folder: keep it out of the tree)
#   in the tree: `if(MDC_FUZZ) add_subdirectory(fuzz) endif()` in tests/CMakeLists.txt
# The proto sources are compiled into the fuzzer itself so they get coverage instrumentation.
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
    project(mdc_fuzz LANGUAGES C)
    set(CMAKE_C_STANDARD 11)
    find_package(PkgConfig REQUIRED)
    pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
    get_filename_component(MDC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
else()
    set(MDC_ROOT ${CMAKE_SOURCE_DIR})
endif()
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(WARNING "fuzz targets need clang (libFuzzer); skipped")
    return()
endif()
file(GLOB MDC_FUZZ_PROTO_SOURCES CONFIGURE_DEPENDS ${MDC_ROOT}/proto/*.c)
add_executable(proto_fuzz proto_fuzz.c ${MDC_FUZZ_PROTO_SOURCES})
target_include_directories(proto_fuzz PRIVATE ${MDC_ROOT}/proto)
target_compile_definitions(proto_fuzz PRIVATE _DEFAULT_SOURCE)
target_compile_options(proto_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined)
target_link_options(proto_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(proto_fuzz PRIVATE PkgConfig::CJSON m)

# ---- core and config targets (helper "deploy", issue 7): bvh, safetensors (+ model loader),
# motion (JSON/CSV readers), config (mdcd's config file and flag parsers). core/ and the two
# server files are compiled here with coverage instrumentation (-fsanitize=fuzzer-no-link);
# scripts/fuzz.sh builds them all and runs each for a bounded time.
if(NOT TARGET PkgConfig::OPENBLAS)
    pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
endif()
if(NOT TARGET PkgConfig::ZLIB)
    pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
endif()
find_package(Threads REQUIRED)
set(MDC_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined)
# MDC_NO_CLONES: clang 14 emits no ifunc for target_clones functions called from other files
# (core/nn.c), so the core would not link; the baseline kernels are what gets fuzzed.
set(MDC_FUZZ_DEFS _POSIX_C_SOURCE=200809L _DEFAULT_SOURCE _GNU_SOURCE MDC_VERSION="fuzz" MDC_NO_CLONES)
file(GLOB MDC_FUZZ_CORE_SOURCES CONFIGURE_DEPENDS ${MDC_ROOT}/core/*.c)
add_library(mdc_fuzz_core OBJECT ${MDC_FUZZ_CORE_SOURCES})
target_include_directories(mdc_fuzz_core PUBLIC ${MDC_ROOT}/core)
target_compile_definitions(mdc_fuzz_core PUBLIC ${MDC_FUZZ_DEFS})
target_compile_options(mdc_fuzz_core PRIVATE ${MDC_FUZZ_FLAGS} -fsanitize=fuzzer-no-link)
target_link_libraries(mdc_fuzz_core PUBLIC PkgConfig::OPENBLAS PkgConfig::ZLIB Threads::Threads m)
foreach(t bvh safetensors motion)
    add_executable(${t}_fuzz ${t}_fuzz.c)
    target_compile_options(${t}_fuzz PRIVATE ${MDC_FUZZ_FLAGS} -fsanitize=fuzzer)
    target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${t}_fuzz PRIVATE mdc_fuzz_core)
endforeach()
add_executable(config_fuzz config_fuzz.c ${MDC_ROOT}/server/config.c ${MDC_ROOT}/server/log.c)
target_include_directories(config_fuzz PRIVATE ${MDC_ROOT}/server)
target_compile_definitions(config_fuzz PRIVATE ${MDC_FUZZ_DEFS})
target_compile_options(config_fuzz PRIVATE ${MDC_FUZZ_FLAGS} -fsanitize=fuzzer)
target_link_options(config_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(config_fuzz PRIVATE m)
