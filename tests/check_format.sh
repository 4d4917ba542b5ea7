#!/usr/bin/env bash
# Fails when a C++ file of the project is not formatted with the repository's .clang-format.
set -euo pipefail
cd "$1"
files=$(git ls-files '*.cpp' '*.h' 2>/dev/null || find core experiments models tests -name '*.cpp' -o -name '*.h')
[ -n "$files" ] || { echo "no C++ files found"; exit 1; }
clang-format --dry-run -Werror $files
echo "$(echo "$files" | wc -l) files formatted"
