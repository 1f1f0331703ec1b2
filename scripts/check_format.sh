#!/usr/bin/env bash
# The C++ sources as clang-format lays them out (.clang-format: Google style, 100 columns).
#   scripts/check_format.sh          lists the files clang-format would change; fails if any
#   scripts/check_format.sh --fix    reformats them in place
# Debian's clang-format-14 (scripts/bootstrap.sh installs it): another version may lay code out
# differently. Exits 77 (CTest: skipped) when it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
formatter=${CLANG_FORMAT:-clang-format-14}
if ! command -v "$formatter" > /dev/null; then
  echo "check_format: $formatter not found (scripts/bootstrap.sh installs it)" >&2
  exit 77
fi
mapfile -t files < <(find lib apps tests fuzz -name '*.h' -o -name '*.cpp' | sort)
if [[ ${1:-} == --fix ]]; then
  "$formatter" -i "${files[@]}"
  exit 0
fi
unformatted=()
for file in "${files[@]}"; do
  "$formatter" --dry-run --Werror "$file" > /dev/null 2>&1 || unformatted+=("$file")
done
if ((${#unformatted[@]})); then
  echo "check_format: ${#unformatted[@]} file(s) differ from $formatter's layout" \
       "(scripts/check_format.sh --fix rewrites them):" >&2
  printf '  %s\n' "${unformatted[@]}" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files laid out as $formatter does"
