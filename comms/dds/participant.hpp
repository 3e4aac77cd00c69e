#pragma once
// Participant: one DDS domain participant with drift's endpoint helpers.
//
// The domain is created explicitly from the Cyclone XML config named in the drift config (so
// a test or a robot PC does not depend on the environment), and shared by every Participant of
// the same domain id in the process (HAL, telemetry, an in-process test peer): the process-wide
// registry keeps it alive while any participant uses it and refuses a second, different
// config for the same domain id. An empty config path falls back to CYCLONEDDS_URI.
//
// `cyclone_threads` (hal.dds.threads.cyclone) gives Cyclone's own threads SCHED_FIFO through a
// generated XML fragment after the user's config (comms/dds/cyclone_threads.hpp). They are set
// when the domain is created: a participant joining an existing domain gets its threads as
// they are (one log line when it asked for others). Refused (no privilege): one log line, and
// Cyclone's threads keep normal scheduling.
//
// Thread contract: create and destroy from non-RT threads; the handles it returns are used
// by the DDS threads of their owner (Cyclone's API is thread-safe).

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>

#include "base/result.hpp"
#include "comms/dds/cyclone_threads.hpp"
#include "comms/dds/entity.hpp"
#include "comms/dds/qos.hpp"

namespace drift::comms::dds {

// {domain_id, config_file}: the Cyclone XML path is absolute; empty = CYCLONEDDS_URI. The type is
// the hal.dds section's (config/hal_dds.hpp).
using ParticipantConfig = config::DdsParticipantConfig;

class Participant {
 public:
  static Result<std::unique_ptr<Participant>> create(const ParticipantConfig& cfg,
                                                     const CycloneThreads& cyclone_threads = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  dds_entity_t get() const { return participant_.get(); }
  uint32_t domainId() const { return domain_id_; }

  Result<Entity> topic(const dds_topic_descriptor_t* type, const std::string& name);
  Result<Entity> writer(const Entity& topic, const QosSpec& qos);
  Result<Entity> reader(const Entity& topic, const QosSpec& qos);
  // A reader whose listener callbacks run on the Cyclone thread that delivers the data (no
  // thread hop of ours); Cyclone copies `listener`, the caller keeps ownership.
  Result<Entity> reader(const Entity& topic, const QosSpec& qos, const dds_listener_t* listener);

 private:
  explicit Participant(uint32_t domain_id) : domain_id_(domain_id) {}
  uint32_t domain_id_;
  Entity participant_;
};

// "what: <Cyclone return code text>".
Error ddsError(const std::string& what, dds_return_t rc);

}  // namespace drift::comms::dds
