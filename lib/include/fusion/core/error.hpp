#pragma once
// Errors of the toolkit. Two kinds (see docs/architecture.md):
//  * a broken invariant is a bug: FUSION_CHECK throws fusion::InternalError, in release builds too;
//  * an expected failure (bad file, unobservable calibration) is a fusion::Error with the exit
//    code of the contract (../shared/contracts/log-format.md), carried up to the app, which
//    prints its one-line message and exits with that code.
#include <stdexcept>
#include <string>

namespace fusion {

/// Exit codes of every tool (log-format contract).
enum class ExitCode : int {
  kDone = 0,
  kInternal = 1,      ///< an internal failure (a bug)
  kInvalidInput = 2,  ///< bad usage or unreadable / invalid input; message names file, line or key
  kUnsolvable = 3,    ///< valid input, but the result cannot be computed; message says what is missing
};

/// An expected failure with the exit code a tool reports for it. what() is one line that names
/// the file and line or key at fault.
class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

/// Unreadable or invalid input (exit code 2).
inline Error InputError(const std::string& message) { return Error(ExitCode::kInvalidInput, message); }
/// Valid input whose result cannot be computed (exit code 3).
inline Error UnsolvableError(const std::string& message) { return Error(ExitCode::kUnsolvable, message); }

/// A broken invariant: a bug in the toolkit or in the caller's use of an API.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace internal {
[[noreturn]] void FailCheck(const char* expr, const char* file, int line, const std::string& msg);
}  // namespace internal

}  // namespace fusion

/// Checks an invariant in every build type; throws fusion::InternalError naming the expression.
#define FUSION_CHECK(cond, msg)                                               \
  do {                                                                        \
    if (!(cond)) ::fusion::internal::FailCheck(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)
