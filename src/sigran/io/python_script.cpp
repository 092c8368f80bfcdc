// run_python_script (python_script.hpp): posix_spawn and wait, the argument vector passed as it is.
#include "sigran/io/python_script.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <string>

extern char** environ;

namespace sigran {

bool run_python_script(const std::filesystem::path& script, const std::filesystem::path& directory) {
  if (script.empty() || !std::filesystem::exists(script)) return false;
  std::string python = "/usr/bin/python3", s = script.string(), d = directory.string();
  char* argv[] = {python.data(), s.data(), d.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv, environ) != 0) return false;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace sigran
