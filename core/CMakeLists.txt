# libmdc_core: everything numeric. Depends on libm, OpenBLAS, pthreads and zlib (the .npz
# reader of core/npy.c: np.savez_compressed members are deflate streams).
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
mdc_glob_sources(MDC_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(mdc_core STATIC ${MDC_CORE_SOURCES})
target_include_directories(mdc_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mdc_core PUBLIC PkgConfig::OPENBLAS PkgConfig::ZLIB Threads::Threads m)
# The elementwise kernels are built twice (AVX2 and baseline) and picked at load time with
# GCC's target_clones. clang 14 names the resolver differently across translation units (the
# link fails) and ThreadSanitizer crashes in ifunc resolvers, so those builds get one version.
if(CMAKE_C_COMPILER_ID MATCHES "Clang" OR MDC_SANITIZE MATCHES "thread")
    target_compile_definitions(mdc_core PRIVATE MDC_NO_CLONES=1)
endif()
