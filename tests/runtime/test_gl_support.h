// Shared by the GL renderer's tests: one renderer per test process, and the skip rule for
// machines without an EGL display (a skip with the reason; a failure under CI=true).
#pragma once

#include <clearroute/gl_renderer.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace clearroute::test {

/// The process's renderer, made on first use; null (with the reason) when EGL gives none.
inline GlRenderer* glRenderer(std::string* why = nullptr) {
  static Result<std::unique_ptr<GlRenderer>> made = GlRenderer::create();
  if (why != nullptr) *why = made.errors.joinedErrors();
  return made.ok() ? made.value->get() : nullptr;
}

}  // namespace clearroute::test

/// Skips the test (locally) or fails it (CI=true) when no EGL display and GL context can be had.
#define CLEARROUTE_REQUIRE_GL()                                                       \
  do {                                                                                \
    std::string why_;                                                                 \
    if (::clearroute::test::glRenderer(&why_) == nullptr) {                           \
      if (::clearroute::test::inCi()) FAIL() << "no GL renderer (CI=true): " << why_; \
      GTEST_SKIP() << "no GL renderer, skipping: " << why_;                           \
    }                                                                                 \
  } while (0)
