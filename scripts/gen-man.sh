#!/usr/bin/env bash
# scripts/gen-man.sh - the manual pages of the .deb, written from the programs themselves.
#
#   scripts/gen-man.sh OUTDIR MDCD MDC MDC_LOAD MDC_STREAM
#
# writes OUTDIR/mdcd.8.gz, mdc.1.gz, mdc-load.1.gz and mdc-stream.1.gz (gzip -9n: no name or
# time stamp, so the package is reproducible). The build runs it (cmake/Install.cmake, target
# man) with the programs it has just linked, so a page always says what the binary does:
#
#  - mdcd.8 is `mdcd --man`, which server/config.c writes from the same option table as
#    --help, --print-config and the config file parser;
#  - mdc.1, mdc-load.1 and mdc-stream.1 wrap each program's --help text (and, for mdc, every
#    subcommand's `mdc CMD --help`) in roff, verbatim; their option rows are printed from the
#    same option tables (clients/common/opts.h) that parse the flags, so a page lists exactly
#    the flags the program takes.
#
# A program that fails to print its help fails the script (exit 1), so a broken page never
# reaches the package silently.
set -euo pipefail
if [[ $# -ne 5 ]]; then
    echo "usage: $0 OUTDIR MDCD MDC MDC_LOAD MDC_STREAM" >&2
    exit 2
fi
out=$1 mdcd=$2 mdc=$3 load=$4 stream=$5
mkdir -p "$out"
version=$("$mdc" --version 2>/dev/null | sed -n 's/^mdc \([0-9.]*\).*/\1/p' || true)
[[ -n $version ]] || version=$("$mdc" --help | sed -n 's/^mdc \([0-9.]*\)$/\1/p')

# roff-escapes stdin for a no-fill block: backslashes, hyphens (so options are searchable),
# and a leading '.' or "'" that would start a request.
esc() { sed -e 's/\\/\\e/g' -e 's/-/\\-/g' -e "s/^\([.']\)/\\\\\&\1/"; }

# help_page NAME SECTION SUMMARY HELP_FILE [EXTRA_FILE]: a page around a --help text.
help_page() {
    local name=$1 sec=$2 summary=$3 help=$4 extra=${5:-}
    local up
    up=$(tr '[:lower:]' '[:upper:]' <<<"$name")
    {
        echo ".\\\" $name.$sec, written by scripts/gen-man.sh from \`$name --help'."
        echo ".TH $(esc <<<"$up") $sec \"\" \"mdcd $version\" \"mdcd manual\""
        echo ".SH NAME"
        echo "$(esc <<<"$name") \\- $(esc <<<"$summary")"
        echo ".SH SYNOPSIS"
        echo ".nf"
        grep -E '^ *(usage:|      +'"$name"' )' "$help" | sed -e 's/^ *usage: *//' -e 's/^ *//' | esc
        echo ".fi"
        echo ".SH DESCRIPTION"
        echo "The text of \\fB$(esc <<<"$name") \\-\\-help\\fR:"
        echo ".PP"
        echo ".nf"
        esc <"$help"
        echo ".fi"
        [[ -n $extra ]] && cat "$extra"
        echo ".SH SEE ALSO"
        echo "\\fBmdcd\\fR(8), \\fBmdc\\fR(1), \\fBmdc\\-stream\\fR(1), \\fBmdc\\-load\\fR(1);"
        echo "/usr/share/doc/mdcd/ (CLIENTS.md, PROTOCOL.md, MOTION.md)"
    } >"$out/$name.$sec"
}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$mdcd" --man >"$out/mdcd.8"

"$mdc" --help >"$tmp/mdc.help"
# one subsection per subcommand, from `mdc CMD --help`
{
    echo ".SH COMMANDS"
    for cmd in $(sed -n '/^commands:/,/^$/s/^  \([a-z][a-z-]*\) .*/\1/p' "$tmp/mdc.help"); do
        "$mdc" "$cmd" --help >"$tmp/cmd.help"
        echo ".SS $(esc <<<"mdc $cmd")"
        echo ".nf"
        esc <"$tmp/cmd.help"
        echo ".fi"
    done
} >"$tmp/mdc.extra"
help_page mdc 1 "offline motion transitions: train, evaluate, complete, compose, IMU" \
    "$tmp/mdc.help" "$tmp/mdc.extra"
"$load" --help >"$tmp/load.help"
help_page mdc-load 1 "load generator for mdcd with latency percentiles" "$tmp/load.help"
"$stream" --help >"$tmp/stream.help"
help_page mdc-stream 1 "one transition or composition through a running mdcd" "$tmp/stream.help"

for p in mdcd.8 mdc.1 mdc-load.1 mdc-stream.1; do
    gzip -9n -f "$out/$p"
done
