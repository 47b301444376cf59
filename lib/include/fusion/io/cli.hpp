#pragma once
// The edge of every tool: runs its body and turns errors into the contract's exit codes with one
// clear line on stderr ("<tool>: <message>"), never a stack trace.
#include <functional>
#include <string>

namespace fusion::io {

/// Runs `body`; fusion::Error -> its code, fusion::InternalError and other exceptions -> 1.
int RunTool(const std::string& tool, const std::function<int()>& body);

}  // namespace fusion::io
