#pragma once
// The edge of every tool: runs its body and turns errors into the contract's exit codes with one
// clear line on stderr ("<tool>: <message>"), never a stack trace.
#include <functional>
#include <string>
#include <vector>

namespace fusion::io {

/// Runs `body`; fusion::Error -> its code, fusion::InternalError and other exceptions -> 1.
int RunTool(const std::string& tool, const std::function<int()>& body);

/// `text` with every control character (a newline, a NUL, ... of a value quoted from a hostile
/// file or argument) written as \\xNN: RunTool's message stays one line of printable bytes.
std::string OneLine(const std::string& text);

/// "1.5,-2,0.3" -> {1.5, -2, 0.3}: a command-line list of numbers. An item that is not a number,
/// or a count that is none of `counts`, is an InputError naming `flag` and the text.
std::vector<double> ParseNumberList(const std::string& text, const std::vector<size_t>& counts, const std::string& flag);

}  // namespace fusion::io
