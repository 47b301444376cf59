#include "fusion/core/error.hpp"

#include <sstream>

namespace fusion::internal {

void FailCheck(const char* expr, const char* file, int line, const std::string& msg) {
  std::ostringstream os;
  os << "internal error: check failed: " << expr << " (" << file << ":" << line << ")";
  if (!msg.empty()) os << ": " << msg;
  throw InternalError(os.str());
}

}  // namespace fusion::internal
