#pragma once
// A ROS 2-like subscriber of driftd's DDS telemetry for the tests of this folder: reliable,
// keep-last 10, volatile (the rclcpp default profile), with the types of ros2_reader_msgs.idl
// (written from the standard .msg definitions, not from driftd's IDL), and plain copies of the
// DiagnosticArray and Status samples it takes.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "ros2_reader_msgs.h"
#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {

struct Entry {
  int level = -1;
  std::string name, message, hardware_id;
  std::vector<std::string> keys;  // in order
  std::map<std::string, std::string> kv;
};

struct Array {
  std::string frame_id;
  int32_t sec = 0;
  std::vector<Entry> status;
  const Entry* find(const std::string& name) const {
    for (const Entry& e : status)
      if (e.name == name) return &e;
    return nullptr;
  }
};

inline Array copyArray(const diagnostic_msgs_msg_dds__DiagnosticArray_& m) {
  Array a;
  a.frame_id = m.header.frame_id;
  a.sec = m.header.stamp.sec;
  for (uint32_t i = 0; i < m.status._length; ++i) {
    const auto& s = m.status._buffer[i];
    Entry e;
    e.level = s.level;
    e.name = s.name;
    e.message = s.message;
    e.hardware_id = s.hardware_id;
    for (uint32_t k = 0; k < s.values._length; ++k) {
      e.keys.emplace_back(s.values._buffer[k].key);
      e.kv[s.values._buffer[k].key] = s.values._buffer[k].value;
    }
    a.status.push_back(std::move(e));
  }
  return a;
}

class Subscriber {
 public:
  explicit Subscriber(uint32_t domain) {
    setenv("CYCLONEDDS_URI", "file://" DRIFT_DDS_LOOPBACK_XML, 1);
    pp_ = dds_create_participant(domain, nullptr, nullptr);
    qos_ = dds_create_qos();
    dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, 10);
  }
  ~Subscriber() {
    dds_delete_qos(qos_);
    if (pp_ > 0) dds_delete(pp_);
  }
  bool ok() const { return pp_ > 0; }
  dds_entity_t reader(const dds_topic_descriptor_t* type, const char* topic) {
    const dds_entity_t t = dds_create_topic(pp_, type, topic, nullptr, nullptr);
    return t < 0 ? t : dds_create_reader(pp_, t, qos_, nullptr);
  }

 private:
  dds_entity_t pp_ = 0;
  dds_qos_t* qos_ = nullptr;
};

// Takes samples of `reader` until `pred` holds for one of them (its copy is returned), or 60 s.
template <typename Msg, typename Copy>
inline bool takeUntil(dds_entity_t reader, const std::function<bool(const Copy&)>& pred,
                      const std::function<Copy(const Msg&)>& copy, Copy* out,
                      uint64_t* samples = nullptr) {
  bool found = false;
  waitFor(
      [&] {
        void* buf[1] = {nullptr};
        dds_sample_info_t info;
        while (dds_take(reader, buf, &info, 1, 1) > 0) {
          if (info.valid_data) {
            if (samples != nullptr) ++*samples;
            Copy c = copy(*static_cast<const Msg*>(buf[0]));
            if (pred(c)) {
              *out = std::move(c);
              found = true;
            }
          }
          dds_return_loan(reader, buf, 1);
          if (found) return true;
        }
        return false;
      },
      60.0);
  return found;
}

inline bool takeArray(dds_entity_t reader, const std::function<bool(const Array&)>& pred,
                      Array* out, uint64_t* samples = nullptr) {
  return takeUntil<diagnostic_msgs_msg_dds__DiagnosticArray_, Array>(
      reader, pred, [](const diagnostic_msgs_msg_dds__DiagnosticArray_& m) { return copyArray(m); },
      out, samples);
}

struct StatusCopy {
  std::string frame_id, fault_reason;
  uint64_t step = 0;
  int fault_state = -1;
};

inline bool takeStatus(dds_entity_t reader, const std::function<bool(const StatusCopy&)>& pred,
                       StatusCopy* out) {
  return takeUntil<drift_msgs_msg_dds__Status_, StatusCopy>(
      reader, pred,
      [](const drift_msgs_msg_dds__Status_& m) {
        return StatusCopy{m.header.frame_id, m.fault_reason, m.step, m.fault_state};
      },
      out);
}

inline uint32_t matchedWriters(dds_entity_t reader) {
  dds_subscription_matched_status_t m{};
  EXPECT_EQ(dds_get_subscription_matched_status(reader, &m), DDS_RETCODE_OK);
  return m.total_count;
}

}  // namespace drift::ops_test
