# Sanitizer and fuzzing flags for every target of the project (the top
# CMakeLists.txt's DEMOCAP_SANITIZE and DEMOCAP_FUZZ; docs/security.md).
# Debian's libraries (gRPC, protobuf, Bullet, SQLite) stay uninstrumented:
# ASan still sees every heap block they get through malloc, TSan does not see
# their atomics (docs/security.md lists what that gives).
if(DEMOCAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEMOCAP_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14): "
                        "libFuzzer is part of clang's compiler-rt")
  endif()
  if(DEMOCAP_SANITIZE STREQUAL "")
    set(DEMOCAP_SANITIZE address)
  elseif(NOT DEMOCAP_SANITIZE STREQUAL "address")
    message(FATAL_ERROR "DEMOCAP_FUZZ runs under ASan + UBSan: DEMOCAP_SANITIZE must be address")
  endif()
  # Coverage feedback for libFuzzer in every library the targets reach; the
  # targets themselves link with -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# The warning list is g++'s (-Wshadow=local); clang (the fuzz and TSan
# folders) does not know all of it.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-Wno-unknown-warning-option)
endif()

if(DEMOCAP_SANITIZE STREQUAL "address")
  # A UBSan finding aborts the test like an ASan one (no printing and going on).
  set(democap_sanitize_flags -fsanitize=address,undefined -fno-sanitize-recover=undefined
                             -fno-omit-frame-pointer)
elseif(DEMOCAP_SANITIZE STREQUAL "thread")
  set(democap_sanitize_flags -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT DEMOCAP_SANITIZE STREQUAL "")
  message(FATAL_ERROR "DEMOCAP_SANITIZE='${DEMOCAP_SANITIZE}': use address (ASan + UBSan) or thread")
endif()
if(democap_sanitize_flags)
  add_compile_options(${democap_sanitize_flags})
  add_link_options(${democap_sanitize_flags})
  message(STATUS "democap: sanitizers ${democap_sanitize_flags}")
endif()
