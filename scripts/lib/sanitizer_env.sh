# Sanitizer settings shared by scripts/sanitize.sh and scripts/fuzz.sh (sourced; $root is the
# repository). Leaks are reported; a suppression for memory a library keeps for the process's
# life goes in tests/sanitizers/lsan.supp (none has been needed). Undefined behaviour halts.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/sanitizers/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
