#include "base/process.hpp"

#include <signal.h>
#include <sys/stat.h>

#include <cerrno>
#include <fstream>
#include <string>

namespace drift::base {

bool processAlive(uint32_t pid) noexcept {
  // A value above INT32_MAX would turn negative as pid_t and address a process group.
  if (pid == 0 || pid > 0x7FFFFFFFU) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

std::string processName(uint32_t pid) {
  if (pid == 0) return {};
  std::ifstream in("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  if (in) std::getline(in, name);
  return name;
}

bool runsSameExecutable(uint32_t pid) {
  if (pid == 0) return false;
  struct stat mine {};
  struct stat theirs {};
  const std::string path = "/proc/" + std::to_string(pid) + "/exe";
  if (::stat("/proc/self/exe", &mine) != 0 || ::stat(path.c_str(), &theirs) != 0) return false;
  return mine.st_dev == theirs.st_dev && mine.st_ino == theirs.st_ino;
}

}  // namespace drift::base
