// Runs this test binary again as a child process (one gtest filter, extra environment), for tests
// that need real processes: ranks of a process group, a writer killed with SIGKILL.
#pragma once

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace endoddc::test {

class ChildProcess {
 public:
  /// Starts `/proc/self/exe --gtest_filter=<filter>` with the parent's environment plus `extra`
  /// (which wins over variables of the same name). Throws std::runtime_error if it cannot start.
  ChildProcess(const std::string& filter, const std::map<std::string, std::string>& extra) {
    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string entry = *e;
      const auto name = entry.substr(0, entry.find('='));
      if (extra.count(name) == 0) env_strings.push_back(entry);
    }
    for (const auto& [name, value] : extra) env_strings.push_back(name + "=" + value);
    std::vector<char*> envp;
    for (auto& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);

    std::string program = "/proc/self/exe";
    std::string filter_arg = "--gtest_filter=" + filter;
    std::vector<char*> argv{program.data(), filter_arg.data(), nullptr};
    if (::posix_spawn(&pid_, program.c_str(), nullptr, nullptr, argv.data(), envp.data()) != 0)
      throw std::runtime_error("cannot start a child process");
  }
  ~ChildProcess() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }

  void kill_now() { ::kill(pid_, SIGKILL); }

  /// Waits up to `timeout` for the child to end; returns its exit code, 128 + signal when killed
  /// by a signal, or -1 on timeout (the child is then killed).
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      int status = 0;
      const pid_t done = ::waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        reaped_ = true;
        if (WIFEXITED(status)) return WEXITSTATUS(status);
        if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
        return -1;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        reaped_ = true;
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
};

/// The value of an environment variable, "" when unset.
inline std::string env_or_empty(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

}  // namespace endoddc::test
