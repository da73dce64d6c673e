# tests/cli/lib/skips.sh - skip accounting for the shell tests (sourced; tests/CMakeLists.txt
# globs only tests/cli/*.sh, so this folder holds no test).
#
# A script that cannot run at all prints "SKIP: why" and exits 77 (ctest's SKIP_RETURN_CODE:
# "Skipped"). A script that runs some checks and has to leave a part out calls
#     skip_case "part name" "why (what to install)"
# for that part, and before it exits
#     skip_summary [RAN]      # RAN: the number of checks that did run (default $cli_ran,
#                             # which a script's check() may count up)
# which prints, when anything was left out, one line in the form the C tests use
# (tests/testutil.h) and .ci/run collects:
#     skipped 2 of 31 cases: notify/syscall part, socket shim
# When nothing ran (RAN is 0) and something was skipped, skip_summary exits 77 itself.
cli_skipped=0 cli_skip_names="" cli_ran=0
skip_case() {
    local name=$1
    shift
    echo "skip    $name: $*"
    cli_skipped=$((cli_skipped + 1))
    cli_skip_names="${cli_skip_names:+$cli_skip_names, }$name"
}
skip_summary() {
    local ran=${1:-$cli_ran}
    [ "$cli_skipped" -gt 0 ] || return 0
    echo "skipped $cli_skipped of $((ran + cli_skipped)) cases: $cli_skip_names"
    if [ "$ran" -eq 0 ]; then exit 77; fi
}
