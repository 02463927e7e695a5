cmake_minimum_required(VERSION 3.25)
project(democap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

# ccache (Debian's package) when installed: rebuilds, other clones and CI on
# a machine that built before reuse the objects (paths taken relative to the
# source tree, the working directory left out of the hash).
find_program(DEMOCAP_CCACHE ccache)
if(DEMOCAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
      CCACHE_NOHASHDIR=1 ${DEMOCAP_CCACHE})
endif()

option(DEMOCAP_WERROR "Treat warnings as errors on democap's own targets" ON)
option(DEMOCAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# Sanitizer and fuzzing builds, each in a build folder of its own
# (tests/fuzz/sanitizers.cmake, docs/security.md): "address" is ASan + UBSan,
# "thread" TSan; DEMOCAP_FUZZ (clang only) adds the libFuzzer targets.
set(DEMOCAP_SANITIZE "" CACHE STRING "Sanitizers for every target: empty, address or thread")
option(DEMOCAP_FUZZ "Build the libFuzzer targets in tests/fuzz (clang, implies address)" OFF)

# All dependencies come from Debian's packages.
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(spdlog REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
# The web viewer's bridge (Boost.Beast, header-only) and its page's npm packages.
find_package(Boost 1.74 REQUIRED)
# Robots (server/robot): URDF parsing and kinematic chains.
find_package(urdfdom REQUIRED)
find_package(orocos_kdl REQUIRED)
# Gross motion (server/robot/gross.cmake): collision checks and C-space planning.
find_package(fcl REQUIRED)
find_package(ompl REQUIRED)
find_program(DEMOCAP_NPM npm REQUIRED)
if(DEMOCAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Bit-exact re-simulation (core/resimulate.h: unchanged settings give the
# stored frames byte for byte, on every platform): no fused multiply-add
# contraction, which aarch64 would do where x86-64 does not. A tick's
# arithmetic goes through democap_geometry (colliders), democap_assembly (mates,
# screws, guidance), democap_core and democap_scene (the tick), a plan's through
# democap_analysis; set for every target of the project so that a new one (a
# robot stage) has it too. Bullet's own code is Debian's build.
add_compile_options(-ffp-contract=off)
include(tests/fuzz/sanitizers.cmake)

# Warnings (and -Werror) on our own targets only.
function(democap_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local
                         -Wnon-virtual-dtor -Wno-unused-parameter)
  if(DEMOCAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# democap_library(NAME SOURCES... [DEPS ...]): one library per module.
function(democap_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  democap_warnings(${name})
endfunction()

enable_testing()
# democap_test(NAME SOURCES... [DEPS ...] [LABELS ...] [TIMEOUT S] [SERIAL]): one gtest
# binary, registered with ctest. SERIAL: its tests run alone (RUN_SERIAL), for
# real-time demonstrations whose hands a loaded machine would make late.
include(GoogleTest)
function(democap_test name)
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    DEMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DEMOCAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  democap_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}" RUN_SERIAL ${serial})
endfunction()

function(democap_benchmark name)
  if(NOT DEMOCAP_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE DEMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  democap_warnings(${name})
endfunction()

add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(storage)
add_subdirectory(clients)
add_subdirectory(tests)

# The service's options (deploy/democap-server.service reads them from
# <prefix>/etc); the server, the client, the catalog and the web assets install
# from their own folders.
install(FILES deploy/democap-server.conf DESTINATION etc)
