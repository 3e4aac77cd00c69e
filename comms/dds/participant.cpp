#include "comms/dds/participant.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

namespace drift::comms::dds {

Error ddsError(const std::string& what, dds_return_t rc) {
  return makeError(what + ": " + dds_strretcode(rc));
}

namespace {

// Domains created by this process: id -> (handle, config, thread request, users). Non-RT only.
struct DomainEntry {
  dds_entity_t handle = 0;  // 0 when the domain was implicitly created (CYCLONEDDS_URI)
  std::string config;
  CycloneThreads threads;  // as asked for by its creator (applied or refused)
  int users = 0;
};
std::mutex g_domains_mutex;
std::map<uint32_t, DomainEntry> g_domains;

std::string threadList(const CycloneThreads& threads) {
  std::string s;
  for (const auto& t : threads)
    s += (s.empty() ? "" : ", ") + t.name + " " + std::to_string(t.priority);
  return s;
}

// The XML fragment for `threads`, or "" (with one log line naming why) when this process may
// not create SCHED_FIFO threads: Cyclone aborts when it cannot create a configured thread.
std::string threadsFragment(uint32_t domain_id, const CycloneThreads& threads) {
  if (threads.empty()) return "";
  int top = 0;
  for (const auto& t : threads)
    top = std::max(top, t.priority);
  const std::string refused = fifoRefusal(top);
  if (!refused.empty()) {
    std::fprintf(stderr,
                 "dds: warning: Cyclone's own threads of domain %u keep normal scheduling "
                 "(hal.dds.threads.cyclone: %s): %s\n",
                 domain_id, threadList(threads).c_str(), refused.c_str());
    return "";
  }
  return cycloneThreadsXml(threads);
}

Result<void> acquireDomain(const ParticipantConfig& cfg, const CycloneThreads& threads) {
  std::lock_guard lock(g_domains_mutex);
  auto it = g_domains.find(cfg.domain_id);
  if (it != g_domains.end()) {
    if (it->second.config != cfg.config_file) {
      return makeError("DDS domain " + std::to_string(cfg.domain_id) +
                       " is already in use in this "
                       "process with config '" +
                       it->second.config + "', not '" + cfg.config_file + "'");
    }
    if (!threads.empty() && threads != it->second.threads) {
      std::fprintf(
          stderr,
          "dds: warning: DDS domain %u was created earlier in this process (Cyclone's "
          "threads: %s); its threads keep that scheduling, not %s\n",
          cfg.domain_id,
          it->second.threads.empty() ? "normal scheduling" : threadList(it->second.threads).c_str(),
          threadList(threads).c_str());
    }
    ++it->second.users;
    return {};
  }
  DomainEntry e;
  e.config = cfg.config_file;
  e.threads = threads;
  e.users = 1;
  std::string user_sources;
  if (!cfg.config_file.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(cfg.config_file, ec)) {
      return makeError("Cyclone DDS config file '" + cfg.config_file + "' does not exist");
    }
    // Cyclone splits its configuration string at commas.
    if (cfg.config_file.find(',') != std::string::npos) {
      return makeError("Cyclone DDS config file '" + cfg.config_file +
                       "': Cyclone cannot open a path with a ','");
    }
    user_sources = "file://" + cfg.config_file;
  } else if (const char* env = std::getenv("CYCLONEDDS_URI"); env != nullptr) {
    user_sources = env;
  }
  const std::string fragment = threadsFragment(cfg.domain_id, threads);
  if (!cfg.config_file.empty() || !fragment.empty()) {
    const std::string config = domainConfigString(user_sources, fragment);
    const dds_entity_t d = dds_create_domain(cfg.domain_id, config.c_str());
    if (d < 0) {
      return ddsError("dds_create_domain(" + std::to_string(cfg.domain_id) + ", " +
                          (user_sources.empty() ? std::string("no user config") : user_sources) +
                          (fragment.empty() ? "" : " + hal.dds.threads.cyclone") + ")",
                      d);
    }
    e.handle = d;
  }
  g_domains.emplace(cfg.domain_id, std::move(e));
  return {};
}

void releaseDomain(uint32_t id) {
  std::lock_guard lock(g_domains_mutex);
  auto it = g_domains.find(id);
  if (it == g_domains.end()) return;
  if (--it->second.users == 0) {
    if (it->second.handle > 0) dds_delete(it->second.handle);
    g_domains.erase(it);
  }
}

}  // namespace

Result<std::unique_ptr<Participant>> Participant::create(const ParticipantConfig& cfg,
                                                         const CycloneThreads& cyclone_threads) {
  if (cfg.domain_id > 230) return makeError("DDS domain id must be in [0, 230]");
  if (auto r = acquireDomain(cfg, cyclone_threads); !r) return makeError(r.error());
  std::unique_ptr<Participant> p(new Participant(cfg.domain_id));
  const dds_entity_t h = dds_create_participant(cfg.domain_id, nullptr, nullptr);
  if (h < 0) {
    releaseDomain(cfg.domain_id);
    return ddsError("dds_create_participant(domain " + std::to_string(cfg.domain_id) + ")", h);
  }
  p->participant_ = Entity(h);
  return p;
}

Participant::~Participant() {
  participant_.reset();
  releaseDomain(domain_id_);
}

Result<Entity> Participant::topic(const dds_topic_descriptor_t* type, const std::string& name) {
  const dds_entity_t t = dds_create_topic(participant_.get(), type, name.c_str(), nullptr, nullptr);
  if (t < 0) return ddsError("dds_create_topic('" + name + "', " + type->m_typename + ")", t);
  return Entity(t);
}

Result<Entity> Participant::writer(const Entity& topic, const QosSpec& qos) {
  const QosPtr q = makeQos(qos);
  const dds_entity_t w = dds_create_writer(participant_.get(), topic.get(), q.get(), nullptr);
  if (w < 0) return ddsError("dds_create_writer", w);
  return Entity(w);
}

Result<Entity> Participant::reader(const Entity& topic, const QosSpec& qos) {
  return reader(topic, qos, nullptr);
}

Result<Entity> Participant::reader(const Entity& topic, const QosSpec& qos,
                                   const dds_listener_t* listener) {
  const QosPtr q = makeQos(qos);
  const dds_entity_t r = dds_create_reader(participant_.get(), topic.get(), q.get(), listener);
  if (r < 0) return ddsError("dds_create_reader", r);
  return Entity(r);
}

}  // namespace drift::comms::dds
