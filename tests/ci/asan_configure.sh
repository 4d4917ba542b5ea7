# Sourced by tests/ci/sanitized.sh and tests/ci/fuzz.sh: configures the one sanitized build folder
# both use (clang 14, ASan+UBSan, the fuzz harnesses, -O2 -g1, no benchmarks), so the two never
# configure it differently and fuzz.sh finds nothing to rebuild after sanitized.sh.
#   asan_configure BUILD_DIR [extra cmake arguments]
# Ninja for a new folder (as scripts/setup.sh); one configured before keeps its generator.
asan_configure() {
  local build=$1
  shift
  local generator=()
  [ -f "$build/CMakeCache.txt" ] || generator=(-G Ninja)
  cmake -S . -B "$build" "${generator[@]}" -DCMAKE_CXX_COMPILER=clang++ -DPROPRIO_FUZZ=ON \
    -DPROPRIO_SANITIZE=address,undefined -DPROPRIO_SANITIZE_OPT_FLAGS='-O2;-g1' \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPROPRIO_BUILD_BENCHMARKS=OFF "$@" > /dev/null
}
