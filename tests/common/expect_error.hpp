#pragma once
// Runs fn, expects it to throw fusion::Error with the contract's invalid-input exit code (2), and
// returns the message, so a test can check that it names the file, line or key.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "fusion/core/error.hpp"

namespace fusion::testing {

inline std::string InputErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
  ADD_FAILURE() << "expected an error";
  return "";
}

}  // namespace fusion::testing
