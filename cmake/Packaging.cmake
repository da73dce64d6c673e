# cmake/Packaging.cmake - CPack: a Debian package of mdcd and its tools.
#
#   cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build -j2
#   (cd build && cpack -G DEB)          -> build/mdcd_0.1.0_amd64.deb
#   dpkg-deb -I build/mdcd_*.deb        control fields (Depends, conffiles)
#   apt install ./build/mdcd_*.deb      install it with its dependencies
#
# Included after cmake/Install.cmake: the package holds exactly what `cmake --install` lays
# out, under the prefix /usr (so /usr/sbin/mdcd, /etc/mdcd/mdcd.conf, ...).
#
# Dependencies: dpkg-shlibdeps finds the shared libraries the binaries link (libc, libuv1,
# libwebsockets17, libcjson1, libopenblas0, libsystemd0). It cannot see
# libwebsockets-evlib-uv: libwebsockets loads that glue with dlopen at run time when mdcd asks
# for its libuv loop, and without it mdcd cannot start. It is declared by hand.
# /etc/mdcd/mdcd.conf is a conffile (a local edit survives upgrades). The maintainer scripts
# reload systemd's view of the unit and stop the service before removal; they do not enable
# it (the default config listens on loopback only; `systemctl enable --now mdcd` when ready).
#
# Lintian (tests/cli/package.sh runs it and fails on any error or warning): the copyright file,
# changelog and manual pages come from cmake/Install.cmake (debian/copyright, debian/changelog,
# scripts/gen-man.sh). The maintainer address uses the reserved top-level domain .invalid
# (RFC 2606): the project has no mailing list, and an address that cannot exist is more
# honest than a guessed one; lintian refuses localhost addresses
# (maintainer-address-is-on-localhost) but accepts this one. Put a real list here once one
# exists. The maintainer scripts restart and stop the unit through deb-systemd-invoke, as
# lintian asks (maintainer-script-calls-systemctl); only daemon-reload and the is-active test
# call systemctl.
set(CPACK_PACKAGE_NAME mdcd)
set(CPACK_PACKAGE_VENDOR "mdcd project")
set(CPACK_PACKAGE_CONTACT "mdcd maintainers <maintainers@mdcd.invalid>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time motion-transition daemon (diffusion model)")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
    "mdcd keeps an MDC-Net diffusion model resident and serves motion\n"
    "transitions between two clips over WebSocket, with batching, streaming,\n"
    "/healthz, /readyz and /metrics. Includes the offline CLI `mdc`, the load\n"
    "generator, the browser viewer and a bundled model for non-commercial use\n"
    "only (see /usr/share/doc/mdcd/copyright).")
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)

set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION net)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libwebsockets-evlib-uv")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "nginx")
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://localhost/mdcd")

# Maintainer scripts and conffiles, generated into the build folder.
set(MDC_DEB_CONTROL ${CMAKE_BINARY_DIR}/deb-control)
set(_src ${MDC_DEB_CONTROL}/src)
file(MAKE_DIRECTORY ${_src})
file(WRITE ${_src}/conffiles "/etc/mdcd/mdcd.conf\n")
file(WRITE ${_src}/postinst [[#!/bin/sh
set -e
if [ "$1" = "configure" ] && [ -d /run/systemd/system ]; then
    systemctl daemon-reload >/dev/null 2>&1 || true
    # a running daemon picks up the new binary on restart, not on reload; one that is not
    # running stays stopped (deb-systemd-invoke: init-system-helpers, essential in Debian)
    if systemctl is-active --quiet mdcd.service; then
        deb-systemd-invoke restart mdcd.service >/dev/null 2>&1 || true
    fi
fi
exit 0
]])
file(WRITE ${_src}/prerm [[#!/bin/sh
set -e
if [ "$1" = "remove" ] && [ -d /run/systemd/system ]; then
    deb-systemd-invoke stop mdcd.service >/dev/null 2>&1 || true
fi
exit 0
]])
file(WRITE ${_src}/postrm [[#!/bin/sh
set -e
if [ -d /run/systemd/system ]; then
    systemctl daemon-reload >/dev/null 2>&1 || true
fi
exit 0
]])
file(COPY ${_src}/postinst ${_src}/prerm ${_src}/postrm DESTINATION ${MDC_DEB_CONTROL}
     FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                      WORLD_READ WORLD_EXECUTE)
file(COPY ${_src}/conffiles DESTINATION ${MDC_DEB_CONTROL})
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${MDC_DEB_CONTROL}/conffiles ${MDC_DEB_CONTROL}/postinst ${MDC_DEB_CONTROL}/prerm
    ${MDC_DEB_CONTROL}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# Source packages are not built: the repository is the source.
set(CPACK_SOURCE_GENERATOR "")
include(CPack)
