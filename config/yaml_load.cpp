#include "config/yaml_load.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <set>
#include <sstream>

#include "config/yaml_node.hpp"

namespace drift::config {

namespace {

const char* fileKind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string at(const std::string& file, const YAML::Mark& m) {
  std::ostringstream os;
  os << file;
  if (m.line >= 0) os << ":" << (m.line + 1) << ":" << (m.column + 1);
  return os.str();
}

// An alias repeats a node without copying it; a chain of them can expand exponentially (the
// "billion laughs"). A real config has a few hundred nodes.
constexpr size_t kMaxVisitedNodes = 200'000;

void checkKeys(const YAML::Node& n, const std::string& path, const std::string& file,
               size_t& visited) {
  if (++visited > kMaxVisitedNodes) {
    throw ConfigError(at(file, n.Mark()) + ": " + (path.empty() ? "<root>" : path) +
                      ": more than " + std::to_string(kMaxVisitedNodes) +
                      " YAML nodes (aliases expand too far)");
  }
  if (n.IsMap()) {
    std::map<std::string, int> seen;  // key -> its first line (1-based)
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) {
        throw ConfigError(at(file, kv.first.Mark()) + ": " + (path.empty() ? "<root>" : path) +
                          ": keys must be plain scalars");
      }
      const std::string k = kv.first.Scalar();
      const std::string kp = path.empty() ? k : path + "." + k;
      const auto [it, fresh] = seen.emplace(k, kv.first.Mark().line + 1);
      if (!fresh) {
        throw ConfigError(at(file, kv.first.Mark()) + ": " + kp + ": duplicate key '" + k +
                          "' (first at line " + std::to_string(it->second) + ")");
      }
      checkKeys(kv.second, kp, file, visited);
    }
  } else if (n.IsSequence()) {
    for (size_t i = 0; i < n.size(); ++i)
      checkKeys(n[i], path + "[" + std::to_string(i) + "]", file, visited);
  }
}

void flatten(const YAML::Node& n, const std::string& path,
             std::map<std::string, std::string>& out) {
  if (n.IsMap()) {
    for (const auto& kv : n) {
      const std::string k = kv.first.Scalar();
      flatten(kv.second, path.empty() ? k : path + "." + k, out);
    }
  } else if (n.IsSequence()) {
    for (size_t i = 0; i < n.size(); ++i)
      flatten(n[i], path + "[" + std::to_string(i) + "]", out);
  } else if (n.IsScalar()) {
    out[path] = n.Scalar();
  }
}

}  // namespace

Result<std::string> readConfigFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return errnoError("cannot open config file '" + path + "'");
  if (!S_ISREG(st.st_mode)) {
    return makeError("config file '" + path + "' is " + fileKind(st.st_mode) +
                     ", not a regular file");
  }
  const auto cap = std::to_string(kMaxConfigBytes);
  if (static_cast<uint64_t>(st.st_size) > kMaxConfigBytes) {
    return makeError("config file '" + path + "' has " + std::to_string(st.st_size) +
                     " bytes; at most " + cap + " are read");
  }
  // O_NONBLOCK: should the path be swapped for a FIFO after stat(), open() still returns at once
  // and the fstat() below refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return errnoError("cannot open config file '" + path + "'");
  struct stat fst {};
  if (::fstat(fd, &fst) != 0 || !S_ISREG(fst.st_mode)) {
    ::close(fd);
    return makeError("config file '" + path + "' is not a regular file");
  }
  std::string text;
  char buf[8192];
  while (true) {
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0) {
      if (errno == EINTR) continue;
      auto e = errnoError("cannot read config file '" + path + "'");
      ::close(fd);
      return e;
    }
    if (got == 0) break;
    text.append(buf, static_cast<size_t>(got));
    if (text.size() > kMaxConfigBytes) {  // it grew since stat()
      ::close(fd);
      return makeError("config file '" + path + "' has more than " + cap + " bytes");
    }
  }
  ::close(fd);
  return text;
}

YAML::Node loadSingleDocument(const std::string& text, const std::string& file) {
  const std::vector<YAML::Node> docs = YAML::LoadAll(text);
  if (docs.size() > 1) {
    // Name the line of the second document's "---" (its node's mark is past it).
    int line = docs[1].Mark().line;  // 0-based
    std::vector<std::string> lines;
    std::istringstream is(text);
    for (std::string l; std::getline(is, l);)
      lines.push_back(l);
    if (line < 0 || line >= static_cast<int>(lines.size()))
      line = static_cast<int>(lines.size()) - 1;
    while (line > 0 && lines[static_cast<size_t>(line)].rfind("---", 0) != 0)
      --line;
    throw ConfigError(file + ":" + std::to_string(line + 1) +
                      ":1: <root>: a second YAML document; a config file holds exactly one");
  }
  YAML::Node root = docs.empty() ? YAML::Node() : docs[0];
  size_t visited = 0;
  checkKeys(root, "", file, visited);
  return root;
}

std::map<std::string, std::string> flattenKeys(const YAML::Node& root) {
  std::map<std::string, std::string> out;
  flatten(root, "", out);
  return out;
}

std::vector<int> onlineCpus() {
  std::vector<int> cpus;
  std::ifstream in("/sys/devices/system/cpu/online");
  std::string list;
  if (in && std::getline(in, list)) {
    std::istringstream is(list);
    for (std::string range; std::getline(is, range, ',');) {
      const auto dash = range.find('-');
      try {
        const int a = std::stoi(range.substr(0, dash));
        const int b = dash == std::string::npos ? a : std::stoi(range.substr(dash + 1));
        for (int c = a; c <= b; ++c)
          cpus.push_back(c);
      } catch (const std::exception&) {
        cpus.clear();
        break;
      }
    }
  }
  if (cpus.empty()) {
    const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
    for (int c = 0; c < (n > 0 ? n : 1); ++c)
      cpus.push_back(c);
  }
  return cpus;
}

std::string describeCpus(const std::vector<int>& cpus) {
  std::string s;
  for (size_t i = 0; i < cpus.size();) {
    size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1)
      ++j;
    if (!s.empty()) s += ",";
    s += std::to_string(cpus[i]);
    if (j > i) s += "-" + std::to_string(cpus[j]);
    i = j + 1;
  }
  return s;
}

}  // namespace drift::config
