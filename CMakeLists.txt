cmake_minimum_required(VERSION 3.18)
project(tumbler LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

# Eigen comes from the cmeel-eigen wheel in the build environment (no manual install step);
# a system Eigen (libeigen3-dev) is the fallback.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(next((os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isdir(os.path.join(p, 'cmeel.prefix'))), ''))"
  OUTPUT_VARIABLE TUMBLER_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE)
if(TUMBLER_CMEEL_PREFIX)
  list(APPEND CMAKE_PREFIX_PATH "${TUMBLER_CMEEL_PREFIX}")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

find_package(OpenMP COMPONENTS CXX)

# The physics core is a static library that never includes pybind11; the module links it.
add_library(tumbler_core STATIC
  cpp/core/contact_params.cc
  cpp/core/materials.cc
  cpp/boundary/triangle_mesh.cc
  cpp/contact/restitution.cc
  cpp/contact/hertz_mindlin.cc
  cpp/contact/contact_model.cc
  cpp/contact/pair_history.cc
  cpp/neighbor/cell_list.cc
  cpp/neighbor/verlet_list.cc
  cpp/engine/blow_up.cc
  cpp/engine/engine.cc
  cpp/engine/pair_forces.cc
  cpp/engine/rebuild.cc
  cpp/engine/spatial_sort.cc
  cpp/engine/step_loop.cc
  cpp/engine/workers.cc
)
target_include_directories(tumbler_core PUBLIC cpp)
target_link_libraries(tumbler_core PUBLIC Eigen3::Eigen)
# Hidden symbols: the core is linked into the module alone, and its calls from one file to
# another (the step loop into the mesh, the contact model, the laws) are then direct, not
# through the PLT, and may be inlined within a file (no semantic interposition).
set_target_properties(tumbler_core PROPERTIES POSITION_INDEPENDENT_CODE ON
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(tumbler_core PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
if(OpenMP_CXX_FOUND)
  target_link_libraries(tumbler_core PUBLIC OpenMP::OpenMP_CXX)
  target_compile_definitions(tumbler_core PUBLIC TUMBLER_HAVE_OPENMP=1)
endif()
# -O3 without -ffast-math and without FMA contraction: results stay IEEE-reproducible (NaN
# checks, bitwise determinism) and identical whichever instruction set the build targets.
# -fno-math-errno only lets sqrt be one instruction (errno is never read). -fno-trapping-math
# lets the compiler evaluate both sides of a select (the contact laws' caps divide on one
# side): without it, GCC vectorises the contact loops only where AVX-512 masks the division,
# and on an AVX2 machine they ran scalar, 3x slower. It changes no value, only the FP
# exception flags, which are never read.
option(TUMBLER_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
target_compile_options(tumbler_core PUBLIC $<$<CONFIG:Release>:-O3> -ffp-contract=off -fno-math-errno
                                          -fno-trapping-math)
if(TUMBLER_NATIVE)
  target_compile_options(tumbler_core PUBLIC -march=native)
endif()
python_add_library(_core MODULE
  cpp/bindings/module.cc
  cpp/bindings/export_contact.cc
  cpp/bindings/export_engine.cc
  WITH_SOABI)
target_link_libraries(_core PRIVATE tumbler_core pybind11::headers)
target_compile_options(_core PRIVATE -Wall -Wextra)
install(TARGETS _core DESTINATION tumbler)

# The git commit of the sources, recorded at build time (tumbler/_build_info.py), so that files
# written by an installed copy name the commit they came from; "unknown" outside a git clone.
find_package(Git QUIET)
set(TUMBLER_GIT_COMMIT "unknown")
if(GIT_FOUND)
  execute_process(COMMAND "${GIT_EXECUTABLE}" rev-parse HEAD
    WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" RESULT_VARIABLE _git_rc
    OUTPUT_VARIABLE _git_head OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(_git_rc EQUAL 0 AND _git_head)
    execute_process(COMMAND "${GIT_EXECUTABLE}" status --porcelain --untracked-files=no -- python cpp CMakeLists.txt pyproject.toml
      WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
      OUTPUT_VARIABLE _git_dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    set(TUMBLER_GIT_COMMIT "${_git_head}")
    if(_git_dirty)
      set(TUMBLER_GIT_COMMIT "${_git_head}-dirty")
    endif()
  endif()
endif()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py"
  "\"\"\"Written by the build (CMakeLists.txt).\"\"\"\n\nGIT_COMMIT = \"${TUMBLER_GIT_COMMIT}\"\n")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" DESTINATION tumbler)
