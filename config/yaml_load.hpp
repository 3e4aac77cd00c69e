#pragma once
// Reading a config file before any section is parsed: what may be read (a regular file of at
// most kMaxConfigBytes, refused before anything is read from it), what counts as one document
// (exactly one; a duplicate key at any depth is an error), and the flat view of every key path
// that the SIGHUP reload diffs (daemon/config_reload.cpp).

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::config {

// A config is a few kilobytes; 1 MiB bounds the parse time and memory of a wrong path.
inline constexpr size_t kMaxConfigBytes = size_t{1} << 20;

// The file's text. Refuses (naming the path) anything but a regular file — a FIFO, a device such
// as /dev/zero, a directory — without opening it for reading, and a file over kMaxConfigBytes.
Result<std::string> readConfigFile(const std::string& path);

// Parses `text` as exactly one YAML document. Throws ConfigError ("file:line:col: key.path: ...")
// on a duplicate key (at any depth, inside lists of maps too), a non-scalar key, a second
// document, or an alias expansion beyond a sane node count; YAML::Exception on syntax errors.
YAML::Node loadSingleDocument(const std::string& text, const std::string& file);

// Every leaf of `root` as "key.path[i].key" -> its scalar text (nulls, empty maps and empty
// lists are no keys: they mean the same as an absent key to every parser).
std::map<std::string, std::string> flattenKeys(const YAML::Node& root);

// The CPUs of this machine that are online (/sys/devices/system/cpu/online, else
// sysconf(_SC_NPROCESSORS_ONLN)); `describeCpus` prints them as "0-3,6".
std::vector<int> onlineCpus();
std::string describeCpus(const std::vector<int>& cpus);

}  // namespace drift::config
