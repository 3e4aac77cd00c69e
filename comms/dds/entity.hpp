#pragma once
// Entity: owns one Cyclone DDS entity handle (participant, topic, reader, writer, waitset,
// condition) and deletes it (with its children) on destruction. Move-only.

#include <dds/dds.h>

#include <utility>

namespace drift::comms::dds {

class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t h) : h_(h) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : h_(std::exchange(o.h_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = std::exchange(o.h_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const { return h_; }
  bool valid() const { return h_ > 0; }
  void reset() {
    if (h_ > 0) dds_delete(h_);
    h_ = 0;
  }

 private:
  dds_entity_t h_ = 0;
};

}  // namespace drift::comms::dds
