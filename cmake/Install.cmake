# cmake/Install.cmake - where `cmake --install` puts mdcd's files (FHS layout).
#
# Included at the end of the top-level CMakeLists.txt. The executables install themselves
# (server/ and clients/: bin/mdc, bin/mdc-load, bin/mdc-stream, sbin/mdcd); this file adds the
# rest. With the prefix /usr (what the .deb uses, cmake/Packaging.cmake):
#
#   /usr/sbin/mdcd                              the daemon
#   /usr/bin/mdc, /usr/bin/mdc-load, ...        the tools
#   /etc/mdcd/mdcd.conf                         default config (deploy/mdcd.conf)
#   /usr/lib/systemd/system/mdcd.service        the unit (deploy/mdcd.service)
#   /usr/share/mdcd/models/default.safetensors  bundled model, when models/ holds one
#   /usr/share/mdcd/web/                        browser viewer, when clients/web/ exists
#   /usr/share/mdcd/skeletons/*.map             skeleton mapping tables (mdc convert --skeleton)
#   /usr/share/doc/mdcd/                        docs, PROTOCOL.md, MODEL_CARD.md, nginx,
#                                               Kubernetes and Prometheus examples, copyright,
#                                               changelog.gz
#   /usr/share/man/man8/mdcd.8.gz, man1/mdc*.1.gz  manual pages (scripts/gen-man.sh)
#
#   cmake --install build --prefix /usr                        the real thing (as root)
#   DESTDIR=/tmp/stage cmake --install build --prefix /usr     a staging root (tests/cli/install.sh)
#
# Design: the unit and the config name absolute paths (/usr/sbin/mdcd, /etc/mdcd/mdcd.conf,
# /usr/share/mdcd/...). Those depend on the prefix, and `cmake --install --prefix P` chooses the
# prefix at install time, after configuration. So the two files are rewritten by install(CODE)
# at install time, from the prefix then in force, with GNUInstallDirs' rule for the config
# folder: prefix /usr -> /etc, /opt/X -> /etc/opt/X, anything else -> PREFIX/etc. The checked-in
# files keep the /usr paths, so `systemd-analyze verify deploy/mdcd.service` checks exactly what
# the .deb ships.
include(GNUInstallDirs)

set(MDC_SYSTEMD_UNITDIR "" CACHE PATH
    "Folder for mdcd.service; empty = PREFIX/lib/systemd/system")

install(CODE [[
    set(_p "${CMAKE_INSTALL_PREFIX}")
    string(REGEX REPLACE "/+$" "" _p "${_p}")
    if(_p STREQUAL "/usr" OR _p STREQUAL "")
        set(_etc "/etc")
        set(_p "/usr")
    elseif(_p MATCHES "^/opt/")
        set(_etc "/etc${_p}")
    else()
        set(_etc "${_p}/etc")
    endif()
    set(MDC_INST_PREFIX "${_p}")
    set(MDC_INST_ETC "${_etc}")
]])

# The config and the unit, with their /usr and /etc paths moved to the install-time layout.
install(CODE "set(MDC_SRC \"${CMAKE_SOURCE_DIR}\")
              set(MDC_STAGE \"${CMAKE_BINARY_DIR}/install-staging\")
              set(MDC_UNITDIR_OPT \"${MDC_SYSTEMD_UNITDIR}\")")
install(CODE [[
    function(mdc_rewrite src dst)
        file(READ "${src}" text)
        string(REPLACE "/usr/sbin/" "${MDC_INST_PREFIX}/sbin/" text "${text}")
        string(REPLACE "/usr/bin/" "${MDC_INST_PREFIX}/bin/" text "${text}")
        string(REPLACE "/usr/share/" "${MDC_INST_PREFIX}/share/" text "${text}")
        string(REPLACE "/etc/mdcd" "${MDC_INST_ETC}/mdcd" text "${text}")
        get_filename_component(dir "${dst}" DIRECTORY)
        file(MAKE_DIRECTORY "${dir}")
        file(WRITE "${dst}" "${text}")
    endfunction()
    # a folder of its own per run: installs and cpack may run side by side (ctest -j)
    string(RANDOM LENGTH 12 _run)
    set(MDC_STAGE "${MDC_STAGE}/${_run}")
    mdc_rewrite("${MDC_SRC}/deploy/mdcd.conf" "${MDC_STAGE}/mdcd.conf")
    mdc_rewrite("${MDC_SRC}/deploy/mdcd.service" "${MDC_STAGE}/mdcd.service")
    if(MDC_UNITDIR_OPT)
        set(_unitdir "${MDC_UNITDIR_OPT}")
    else()
        set(_unitdir "${MDC_INST_PREFIX}/lib/systemd/system")
    endif()
    # file(INSTALL) adds $DESTDIR and records the files in install_manifest.txt.
    file(INSTALL DESTINATION "${MDC_INST_ETC}/mdcd" TYPE FILE
         PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
         FILES "${MDC_STAGE}/mdcd.conf")
    file(INSTALL DESTINATION "${_unitdir}" TYPE FILE
         PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
         FILES "${MDC_STAGE}/mdcd.service")
    file(REMOVE_RECURSE "${MDC_STAGE}")
]])

# Data: relative destinations follow the install-time prefix by themselves.
set(MDC_INSTALL_PKGDATADIR ${CMAKE_INSTALL_DATADIR}/mdcd)
if(EXISTS ${CMAKE_SOURCE_DIR}/models/default.safetensors)
    install(FILES ${CMAKE_SOURCE_DIR}/models/default.safetensors
            DESTINATION ${MDC_INSTALL_PKGDATADIR}/models)
else()
    message(STATUS "mdcd install: models/default.safetensors absent; no bundled model "
                   "(point `model` in /etc/mdcd/mdcd.conf at one)")
endif()
if(IS_DIRECTORY ${CMAKE_SOURCE_DIR}/clients/web)
    install(DIRECTORY ${CMAKE_SOURCE_DIR}/clients/web/ DESTINATION ${MDC_INSTALL_PKGDATADIR}/web
            PATTERN "node_modules" EXCLUDE PATTERN ".gitignore" EXCLUDE
            PATTERN "*.test.*" EXCLUDE PATTERN "mdc" EXCLUDE)
    # clients/web/mdc is a symbolic link to the JavaScript client library (clients/js/src), so
    # the pages import it without a bundler; install copies the files in its place
    install(DIRECTORY ${CMAKE_SOURCE_DIR}/clients/js/src/ DESTINATION ${MDC_INSTALL_PKGDATADIR}/web/mdc)
endif()
file(GLOB MDC_SKELETON_MAPS ${CMAKE_SOURCE_DIR}/skeletons/*.map)
if(MDC_SKELETON_MAPS)
    install(FILES ${MDC_SKELETON_MAPS} ${CMAKE_SOURCE_DIR}/skeletons/README.md
            DESTINATION ${MDC_INSTALL_PKGDATADIR}/skeletons)
endif()

# Manual pages (section 8 for the daemon, 1 for the tools), written at build time from the
# programs just linked: `mdcd --man` from its option table, the tools' pages from their
# --help (scripts/gen-man.sh), so a page cannot drift from the binary it describes.
if(TARGET mdcd AND TARGET mdc AND TARGET mdc-load AND TARGET mdc-stream)
    set(MDC_MAN_DIR ${CMAKE_BINARY_DIR}/man)
    set(MDC_MAN_PAGES ${MDC_MAN_DIR}/mdcd.8.gz ${MDC_MAN_DIR}/mdc.1.gz
                      ${MDC_MAN_DIR}/mdc-load.1.gz ${MDC_MAN_DIR}/mdc-stream.1.gz)
    add_custom_command(OUTPUT ${MDC_MAN_PAGES}
        COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/gen-man.sh ${MDC_MAN_DIR} $<TARGET_FILE:mdcd>
                $<TARGET_FILE:mdc> $<TARGET_FILE:mdc-load> $<TARGET_FILE:mdc-stream>
        DEPENDS mdcd mdc mdc-load mdc-stream ${CMAKE_SOURCE_DIR}/scripts/gen-man.sh
        COMMENT "Writing the manual pages (scripts/gen-man.sh)" VERBATIM)
    add_custom_target(man ALL DEPENDS ${MDC_MAN_PAGES})
    install(FILES ${MDC_MAN_DIR}/mdcd.8.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
    install(FILES ${MDC_MAN_DIR}/mdc.1.gz ${MDC_MAN_DIR}/mdc-load.1.gz
                  ${MDC_MAN_DIR}/mdc-stream.1.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
    message(STATUS "mdcd install: no manual pages (mdcd, mdc-load or mdc-stream not built)")
endif()

# Debian's copyright and changelog files: /usr/share/doc/mdcd/copyright (which also carries
# the bundled model's non-commercial licence) and the changelog, gzip -9n as Debian policy
# wants. mdcd is a native package (the repository is its upstream and its version has no
# Debian revision), so the file is changelog.gz: lintian names changelog.Debian.gz in a native
# package a mistake (wrong-name-for-changelog-of-native-package). debian/changelog's version
# must be the project's (tests/cli/package.sh checks it).
set(MDC_DEB_CHANGELOG ${CMAKE_BINARY_DIR}/changelog.gz)
add_custom_command(OUTPUT ${MDC_DEB_CHANGELOG}
    COMMAND sh -c "gzip -9n -c < \"$1\" > \"$2\"" sh ${CMAKE_SOURCE_DIR}/debian/changelog
            ${MDC_DEB_CHANGELOG}
    DEPENDS ${CMAKE_SOURCE_DIR}/debian/changelog VERBATIM)
add_custom_target(deb_changelog ALL DEPENDS ${MDC_DEB_CHANGELOG})

# Documentation and deployment examples.
set(MDC_INSTALL_DOCDIR ${CMAKE_INSTALL_DATADIR}/doc/mdcd)
file(GLOB MDC_DOCS ${CMAKE_SOURCE_DIR}/docs/*.md)
# docs/README.md is the index of the repository's docs/ folder; the doc folder's README.md is
# the project's own README.
list(REMOVE_ITEM MDC_DOCS ${CMAKE_SOURCE_DIR}/docs/README.md)
foreach(f README.md proto/PROTOCOL.md models/MODEL_CARD.md)
    if(EXISTS ${CMAKE_SOURCE_DIR}/${f})
        list(APPEND MDC_DOCS ${CMAKE_SOURCE_DIR}/${f})
    endif()
endforeach()
install(FILES ${MDC_DOCS} DESTINATION ${MDC_INSTALL_DOCDIR})
install(FILES ${CMAKE_SOURCE_DIR}/debian/copyright ${MDC_DEB_CHANGELOG}
        DESTINATION ${MDC_INSTALL_DOCDIR})
foreach(d nginx k8s prometheus)
    if(IS_DIRECTORY ${CMAKE_SOURCE_DIR}/deploy/${d})
        install(DIRECTORY ${CMAKE_SOURCE_DIR}/deploy/${d} DESTINATION ${MDC_INSTALL_DOCDIR}/examples
               )
    endif()
endforeach()
