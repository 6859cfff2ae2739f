// The top level of every mocast program: whatever escapes main's body as an exception ends the
// program with a clear message and exit code 2 instead of std::terminate's SIGABRT (exit 134).
// Out of memory (std::bad_alloc) is the expected case: a hostile input can ask for more than
// the machine has even inside the limits of common/limits.h.
#pragma once

#include <cstdio>
#include <exception>
#include <new>

namespace mocast {

// Runs body() and returns its exit code, or 2 after printing "<program>: out of memory" (or
// the exception's text) on stderr.
template <class Body>
int run_guarded(const char* program, Body&& body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: out of memory (the input needs more than this machine can give)\n", program);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", program, e.what());
  }
  return 2;
}

}  // namespace mocast
