# Fixes lcm-gen 1.5.3's C++ decoding of string fields in the generated headers of DIR.
# The generated code reads the field's int32 length n (the bytes plus the terminating NUL),
# checks only n > maxlen - pos, and copies n - 1 bytes. Two faults, both found by
# tests/fuzz/fuzz_lcm_decode (inputs in tests/fuzz/regressions/fuzz_lcm_decode/):
#  - n = INT32_MIN: n - 1 is a signed overflow, wraps to INT32_MAX, and std::string::assign()
#    reads 2 GB past the message (n <= 0 otherwise threw std::length_error);
#  - a NUL inside the n - 1 bytes (or no NUL at the end): the string keeps it, but the
#    generated encoder writes strings up to their first NUL (strlen), so re-encoding gives a
#    shorter message than getEncodedSize() says (a logged or re-published copy is corrupt).
# The check becomes: n >= 1, n <= maxlen - pos, and the first NUL of the n bytes is the last;
# otherwise decode() returns -1 like for any other malformed message.
#   cmake -DDIR=<dir with the generated .hpp> -P patch_cpp_string_decode.cmake
cmake_minimum_required(VERSION 3.22)
file(GLOB headers "${DIR}/*.hpp")
set(unpatched "if\\(__([A-Za-z0-9_]+)_len__ > maxlen - pos\\) return -1")
set(patched "if\\(__([A-Za-z0-9_]+)_len__ < 1 \\|\\| __([A-Za-z0-9_]+)_len__ > maxlen - pos \\|\\| memchr")
foreach(h ${headers})
  file(READ "${h}" text)
  string(REGEX MATCHALL "\\.assign\\(" copies "${text}")
  string(REGEX MATCHALL "${unpatched}" to_patch "${text}")
  string(REGEX MATCHALL "${patched}" done "${text}")
  list(LENGTH copies n_copies)
  list(LENGTH to_patch n_to_patch)
  list(LENGTH done n_done)
  math(EXPR n_checks "${n_to_patch} + ${n_done}")
  if(NOT n_copies EQUAL n_checks)
    # lcm-gen's output changed: look at the new decoder before trusting it.
    message(FATAL_ERROR "${h}: ${n_copies} string copies but ${n_checks} length checks of the "
                        "expected form; see lcmtypes/patch_cpp_string_decode.cmake")
  endif()
  if(n_to_patch GREATER 0)
    string(REGEX REPLACE "${unpatched}"
           "if(__\\1_len__ < 1 || __\\1_len__ > maxlen - pos || memchr(static_cast<const char*>(buf) + offset + pos, 0, __\\1_len__) != static_cast<const char*>(buf) + offset + pos + __\\1_len__ - 1) return -1"
           text "${text}")
    file(WRITE "${h}" "${text}")
  endif()
endforeach()
