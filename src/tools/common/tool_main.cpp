#include "tool_main.h"

#include <c10/util/Exception.h>

#include <exception>
#include <iostream>

namespace endoddc::tools {

int run_tool(const std::string& program, const std::function<int()>& body, std::ostream& err) {
  try {
    return body();
  } catch (const c10::Error& e) {
    err << program << ": error: " << e.what_without_backtrace() << "\n";
  } catch (const std::exception& e) {
    err << program << ": error: " << e.what() << "\n";
  } catch (...) {
    err << program << ": error: unknown exception\n";
  }
  return 1;
}

int run_tool(const std::string& program, const std::function<int()>& body) {
  return run_tool(program, body, std::cerr);
}

}  // namespace endoddc::tools
