#!/usr/bin/env bash
# The engine under sanitizers, on a reduced test set (called by .ci/run after the test suite).
#
#   ASan + UBSan: the engine's tests through the bindings (API, bad input, neighbour search,
#                 collisions, materials, the law's parts, the state registry), one thread and
#                 two; any report fails the run.
#   TSan:         the tests that run two or more threads (cpp/core/tsan.h tells TSan about the
#                 OpenMP barriers, which GCC's uninstrumented libgomp hides from it).
#
# Each build is a plain CMake build of the _core module only, staged next to a copy of the
# Python package and imported through PYTHONPATH: the installed tumbler is not touched.
# Budget: < 15 min on 2 cores (builds included); the time of each part is printed.
# TUMBLER_SANITIZERS=asan or =tsan runs one part only.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY=${PYTHON:-python}
PY_EXE=$("$PY" -c 'import sys; print(sys.executable)')
CXX=${CXX:-c++}
BUILD=${TUMBLER_SANITIZER_BUILD:-$ROOT/build/sanitizers}
JOBS=${TUMBLER_SANITIZER_JOBS:-2}

# The build requirements of pyproject.toml (pip builds in an isolated environment otherwise).
"$PY" -m pip install -q "pybind11>=2.12" "cmeel-eigen>=3.4"

ASAN_TESTS=(tests/test_api.py tests/test_bad_input.py tests/test_limits.py
            tests/test_neighbor_search.py tests/validation/test_collisions.py
            tests/validation/test_rolling_laws.py tests/validation/test_materials_engine.py
            tests/validation/test_sub_models.py tests/test_state_registry.py
            tests/validation/test_mesh_wall.py tests/experiments/test_meshes.py)
TSAN_TESTS=(tests/test_api.py::test_bitwise_deterministic
            tests/test_api.py::test_adaptive_threads_never_change_the_result
            tests/test_api.py::test_spatial_sort_reorders_rows_consistently
            "tests/test_api.py::test_workers_split_along_a_long_periodic_drum_agree_with_one[2]"
            "tests/test_neighbor_search.py"
            "tests/validation/test_pair_friction.py")

# build NAME FLAGS: the _core module with FLAGS, staged in $BUILD/NAME/pkg
build() {
    local name=$1 flags=$2 dir=$BUILD/$1
    local start=$SECONDS
    mkdir -p "$BUILD"
    cmake -S "$ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_COMPILER="$CXX" -DPython_EXECUTABLE="$PY_EXE" \
        -Dpybind11_DIR="$("$PY" -m pybind11 --cmakedir)" \
        -DCMAKE_CXX_FLAGS="$flags -fno-omit-frame-pointer" \
        -DCMAKE_MODULE_LINKER_FLAGS="$flags" > "$dir.configure.log" 2>&1 ||
        { cat "$dir.configure.log"; return 1; }
    cmake --build "$dir" --target _core -j "$JOBS" > "$dir.build.log" 2>&1 ||
        { tail -50 "$dir.build.log"; return 1; }
    rm -rf "$dir/pkg"
    mkdir -p "$dir/pkg"
    cp -r "$ROOT/python/tumbler" "$dir/pkg/"
    cp "$dir"/_core*.so "$dir/pkg/tumbler/"
    echo "sanitizers: built $name in $((SECONDS - start)) s"
}

# check NAME RUNTIME_LIBS TESTS...: pytest on the staged package, the sanitizer runtime preloaded
# (python itself is not instrumented). --capture=sys: a report written to fd 2 just before the
# sanitizer ends the process must not vanish in pytest's captured output.
check() {
    local name=$1 preload=$2
    shift 2
    local start=$SECONDS
    # The interpreter itself, not a launcher: `python` may be a shell script (a pyenv shim),
    # and bash under a preloaded TSan runtime crashes before Python starts.
    "${PREFIX[@]}" env LD_PRELOAD="$preload" PYTHONPATH="$BUILD/$name/pkg" \
        "$PY_EXE" -m pytest -q -p no:cacheprovider -o addopts="--import-mode=importlib" \
        --capture=sys -m "not slow" "$@"
    echo "sanitizers: $name tests passed in $((SECONDS - start)) s"
}

lib() { "$CXX" -print-file-name="$1"; }

# Reports end the process (halt_on_error) with a non-zero status: the CI fails.
export ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:abort_on_error=1:detect_stack_use_after_return=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export TSAN_OPTIONS="halt_on_error=1:report_signal_unsafe=0:suppressions=$ROOT/.ci/tsan.supp"
export OMP_WAIT_POLICY=passive  # sanitized spinning on 2 cores shared with other work
total=$SECONDS

PREFIX=()
PARTS=${TUMBLER_SANITIZERS:-asan,tsan}
if [[ $PARTS == *asan* ]]; then
    build asan "-fsanitize=address,undefined -fno-sanitize-recover=all"
    check asan "$(lib libasan.so) $(lib libubsan.so)" "${ASAN_TESTS[@]}"
fi
if [[ $PARTS == *tsan* ]]; then
    build tsan "-fsanitize=thread"
    # TSan needs a low-entropy address space (newer kernels randomise mmap too widely for it).
    if setarch "$(uname -m)" -R true 2>/dev/null; then PREFIX=(setarch "$(uname -m)" -R); fi
    check tsan "$(lib libtsan.so)" "${TSAN_TESTS[@]}"
fi
echo "sanitizers: all done in $((SECONDS - total)) s"
