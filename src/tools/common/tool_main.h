// The one error boundary of every endoddc_* executable: a main hands its body to run_tool, which
// prints any exception as a single line "<program>: error: <what>" (libtorch errors without their
// C++ backtrace, which means nothing to a user) and returns the exit status.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace endoddc::tools {

/// Runs `body` and returns its exit status; an exception becomes a one-line message on `err` and
/// exit status 1.
int run_tool(const std::string& program, const std::function<int()>& body, std::ostream& err);
/// The same on std::cerr.
int run_tool(const std::string& program, const std::function<int()>& body);

}  // namespace endoddc::tools
