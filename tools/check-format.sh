#!/usr/bin/env bash
# Checks that every tracked C++ file is as `clang-format -i` (the repository's .clang-format) would
# leave it: exactly the files and the formatter that `tools/check-format.sh --fix` applies.
#   tools/check-format.sh         exit 0 when all are formatted, else 1 and the list of files
#   tools/check-format.sh --fix   format them in place
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-format >/dev/null || { echo "check-format: clang-format is not installed" >&2; exit 2; }
mapfile -t files < <(git ls-files -- '*.cpp' '*.hpp' '*.h' '*.cc')
if [ "${1:-}" = "--fix" ]; then
    clang-format -i "${files[@]}"
    exit 0
fi
# One clang-format run over every file; it reports each line it would change as
# "FILE:LINE:COL: error: code should be clang-formatted".
status=0
out=$(clang-format --dry-run -Werror "${files[@]}" 2>&1) || status=$?
if [ $status -ne 0 ]; then
    mapfile -t bad < <(printf '%s\n' "$out" | grep -oE '^[^:]+:[0-9]+:[0-9]+: (error|warning)' | cut -d: -f1 | sort -u)
    [ ${#bad[@]} -gt 0 ] || { printf '%s\n' "$out" >&2; exit 1; }
    echo "check-format: ${#bad[@]} of ${#files[@]} files differ from .clang-format (tools/check-format.sh --fix):" >&2
    printf '  %s\n' "${bad[@]}" >&2
    exit 1
fi
echo "check-format: ${#files[@]} files formatted"
