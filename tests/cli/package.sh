#!/usr/bin/env bash
# tests/cli/package.sh - CPack builds the .deb, and the .deb is what it should be.
#
#  - `cpack -G DEB` on $MDC_BUILD_DIR (output in a temp folder) makes mdcd_<version>_<arch>.deb;
#  - control: Package mdcd, the project's version, Depends naming libwebsockets-evlib-uv (which
#    no tool can detect: lws dlopen()s it) plus the libraries dpkg-shlibdeps found (libuv1,
#    libwebsockets17, libcjson1, libopenblas0, libc6); every dependency is installed here, so
#    the package installs on this system; /etc/mdcd/mdcd.conf is a conffile; the maintainer
#    scripts are executable and pass `sh -n`;
#  - contents: /usr/sbin/mdcd, /usr/bin/mdc, /etc/mdcd/mdcd.conf, the unit under
#    /usr/lib/systemd/system, the docs; unpacked with dpkg-deb -x, the unit and config are the
#    checked-in files and the packaged mdcd accepts the packaged config (--print-config);
#  - Debian's files: /usr/share/doc/mdcd/copyright with the bundled model's CC BY-NC 4.0 and
#    the CMU and Bandai Namco acknowledgements, changelog.gz whose latest version is the
#    package's, a Maintainer that is not a localhost address, manual pages for mdcd (8) and
#    mdc, mdc-load, mdc-stream (1), where mdcd.8 names every option `mdcd --help` does;
#  - lintian on the .deb reports no error and no warning (when lintian is not installed that
#    one check is counted as skipped; scripts/install-deps.sh installs it);
#  - the time it took (15 s here on 2 cores; a note is printed past 60 s).
set -u
fail=0 passed=0 failed=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { skip_summary $((passed + failed)); echo "$passed passed, $failed failed, $cli_skipped skipped"; exit $fail; }
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${MDC_BUILD_DIR:-$src/build}
for tool in cpack dpkg-deb dpkg-shlibdeps; do
    if ! command -v $tool >/dev/null; then
        echo "SKIP: $tool not installed (Debian packages cmake, dpkg-dev)"
        exit 77
    fi
done
if [[ ! -f $build/CPackConfig.cmake ]]; then
    echo "SKIP: $build/CPackConfig.cmake absent (configure with cmake/Packaging.cmake included)"
    exit 77
fi
if [[ ! -x $build/server/mdcd ]]; then
    echo "SKIP: $build has no mdcd (built with MDC_BUILD_SERVER=OFF?)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

t0=$(date +%s.%N)
timeout 300 cpack --config "$build/CPackConfig.cmake" -G DEB -B "$tmp/pkg" >"$tmp/cpack.log" 2>&1
rc=$?
t1=$(date +%s.%N)
secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
check "cpack -G DEB: exit 0 ($secs s)" test $rc -eq 0
version=$(sed -n 's/^project(mdcd VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
arch=$(dpkg --print-architecture)
deb=$tmp/pkg/mdcd_${version}_${arch}.deb
check "package file mdcd_${version}_${arch}.deb" test -s "$deb"
if [[ ! -s $deb ]]; then
    tail -20 "$tmp/cpack.log" | sed 's/^/    /'
    finish
fi
echo "package: $(basename "$deb"), $(stat -c %s "$deb") bytes"
dpkg-deb -I "$deb" >"$tmp/info.txt"
dpkg-deb -f "$deb" Depends >"$tmp/depends.txt"
echo "Depends: $(cat "$tmp/depends.txt")"
check "Package: mdcd" test "$(dpkg-deb -f "$deb" Package)" = mdcd
check "Version: $version" test "$(dpkg-deb -f "$deb" Version)" = "$version"
check "Description: summary and an extended text without list separators" \
    bash -c "dpkg-deb -f '$deb' Description | tail -n +2 | grep -q . && ! dpkg-deb -f '$deb' Description | grep -q '^ ;'"
check "Architecture: $arch" test "$(dpkg-deb -f "$deb" Architecture)" = "$arch"
check "Depends names libwebsockets-evlib-uv" grep -qE "(^|, )libwebsockets-evlib-uv($|,| )" "$tmp/depends.txt"
for lib in libuv1 libwebsockets17 libcjson1 libopenblas0 libc6; do
    check "Depends names $lib (dpkg-shlibdeps)" grep -qE "(^|, )$lib($|,| )" "$tmp/depends.txt"
done
# Each dependency (first alternative that is installed) must be satisfied on this system.
unmet=""
IFS=',' read -ra deps <"$tmp/depends.txt"
for d in "${deps[@]}"; do
    ok=""
    IFS='|' read -ra alts <<<"$d"
    for a in "${alts[@]}"; do
        name=$(awk '{print $1}' <<<"$a")
        dpkg-query -W -f='${Status}' "$name" 2>/dev/null | grep -q "install ok installed" && ok=1
    done
    [[ -z $ok ]] && unmet+="$d;"
done
check "every dependency is installed here${unmet:+ (unmet: $unmet)}" test -z "$unmet"
mkdir -p "$tmp/control"
dpkg-deb -e "$deb" "$tmp/control"
check "conffiles: /etc/mdcd/mdcd.conf" grep -qx "/etc/mdcd/mdcd.conf" "$tmp/control/conffiles"
for s in postinst prerm postrm; do
    check "$s: executable, sh -n clean" bash -c "test -x '$tmp/control/$s' && sh -n '$tmp/control/$s'"
done
dpkg-deb -c "$deb" | awk '{print $6}' >"$tmp/contents.txt"
for f in ./usr/sbin/mdcd ./usr/bin/mdc ./etc/mdcd/mdcd.conf ./usr/lib/systemd/system/mdcd.service \
    ./usr/share/doc/mdcd/SERVER.md; do
    check "contains $f" grep -qx "$f" "$tmp/contents.txt"
done
[[ -f $src/models/default.safetensors ]] &&
    check "contains the bundled model" grep -qx "./usr/share/mdcd/models/default.safetensors" "$tmp/contents.txt"
check "nothing under /usr/local or the build folder" \
    bash -c "! grep -qE '^\./usr/local|$build' '$tmp/contents.txt'"
dpkg-deb -x "$deb" "$tmp/root"
check "packaged unit is deploy/mdcd.service" cmp -s "$src/deploy/mdcd.service" "$tmp/root/usr/lib/systemd/system/mdcd.service"
check "packaged config is deploy/mdcd.conf" cmp -s "$src/deploy/mdcd.conf" "$tmp/root/etc/mdcd/mdcd.conf"
"$tmp/root/usr/sbin/mdcd" --config "$tmp/root/etc/mdcd/mdcd.conf" --print-config >"$tmp/print.txt" 2>&1
check "packaged mdcd accepts the packaged config" test $? -eq 0
check "packaged binaries are stripped" bash -c "file '$tmp/root/usr/sbin/mdcd' | grep -q ', stripped'"

# Debian's files and the manual pages.
doc=$tmp/root/usr/share/doc/mdcd
check "contains /usr/share/doc/mdcd/copyright" test -s "$doc/copyright"
check "copyright: the model's CC BY-NC 4.0 and the model card" \
    bash -c "grep -q '^License: CC-BY-NC-4.0' '$doc/copyright' && grep -q 'MODEL_CARD.md' '$doc/copyright' && test -s '$doc/MODEL_CARD.md'"
check "copyright: the CMU and Bandai Namco acknowledgements" \
    bash -c "grep -q 'NSF EIA-0196217' '$doc/copyright' && grep -q 'arXiv:2306.08861' '$doc/copyright'"
cl_version=$(zcat "$doc/changelog.gz" 2>/dev/null | sed -n '1s/^mdcd (\([^)]*\)).*/\1/p')
check "changelog.gz: latest entry is version $version (found '${cl_version}')" test "$cl_version" = "$version"
maint=$(dpkg-deb -f "$deb" Maintainer)
echo "Maintainer: $maint"
check "Maintainer: a name and an address, not on localhost" \
    bash -c "[[ '$maint' =~ ^[^\<]+\ \<[^@\>]+@[^@\>]+\>$ ]] && ! [[ '$maint' =~ localhost ]]"
for p in man8/mdcd.8.gz man1/mdc.1.gz man1/mdc-load.1.gz man1/mdc-stream.1.gz; do
    check "contains /usr/share/man/$p" test -s "$tmp/root/usr/share/man/$p"
done
"$tmp/root/usr/sbin/mdcd" --help | grep -oE '^  --[a-z0-9_]+' | sed 's/^  --//' >"$tmp/options.txt"
zcat "$tmp/root/usr/share/man/man8/mdcd.8.gz" | sed -n 's/^\\fB\\-\\-\([a-z0-9_]*\)\\fR.*/\1/p' >"$tmp/man-options.txt"
missing=$(grep -vxF -f "$tmp/man-options.txt" "$tmp/options.txt" | tr '\n' ' ')
check "mdcd.8 names all $(wc -l <"$tmp/options.txt") options of mdcd --help${missing:+ (missing: $missing)}" \
    test -z "$missing" -a -s "$tmp/options.txt"

# lintian: no error, no warning. Info and pedantic tags are printed, not judged.
if command -v lintian >/dev/null; then
    lintian --info --display-info --pedantic "$deb" >"$tmp/lintian.txt" 2>&1
    lrc=$?
    grep -v 'running with root privileges' "$tmp/lintian.txt" | grep -E '^[EWIPX]: ' | sed 's/^/    /'
    bad=$(grep -cE '^[EW]: ' "$tmp/lintian.txt")
    check "lintian $(lintian --version | awk '{print $2}'): $bad errors or warnings (exit $lrc)" \
        test "$bad" -eq 0 -a $lrc -eq 0
else
    skip_case "lintian" "not installed (apt-get install lintian; scripts/install-deps.sh does)"
fi

awk -v s="$secs" 'BEGIN { exit !(s >= 60) }' &&
    echo "note: cpack took $secs s (over 60 s: this test would belong in the slow label)"
finish
