#include "comms/dds/qos.hpp"

namespace drift::comms::dds {

QosPtr makeQos(const QosSpec& spec) {
  QosPtr q(dds_create_qos());
  dds_qset_reliability(q.get(),
                       spec.reliability == Reliability::kReliable ? DDS_RELIABILITY_RELIABLE
                                                                  : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(10));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, static_cast<int32_t>(spec.depth));
  dds_qset_durability(q.get(), spec.durability == Durability::kVolatile
                                   ? DDS_DURABILITY_VOLATILE
                                   : DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}

Result<QosSpec> entityQos(dds_entity_t e) {
  QosPtr q(dds_create_qos());
  const dds_return_t rc = dds_get_qos(e, q.get());
  if (rc != DDS_RETCODE_OK) return makeError(std::string("dds_get_qos: ") + dds_strretcode(rc));
  QosSpec s;
  dds_reliability_kind_t rk{};
  dds_duration_t block = 0;
  dds_history_kind_t hk{};
  int32_t depth = 0;
  dds_durability_kind_t dk{};
  if (!dds_qget_reliability(q.get(), &rk, &block) || !dds_qget_history(q.get(), &hk, &depth) ||
      !dds_qget_durability(q.get(), &dk)) {
    return makeError("entity QoS lacks reliability/history/durability");
  }
  if (hk != DDS_HISTORY_KEEP_LAST) return makeError("entity QoS history is not keep-last");
  s.reliability =
      rk == DDS_RELIABILITY_RELIABLE ? Reliability::kReliable : Reliability::kBestEffort;
  s.depth = static_cast<uint32_t>(depth);
  s.durability =
      dk == DDS_DURABILITY_VOLATILE ? Durability::kVolatile : Durability::kTransientLocal;
  return s;
}

const char* toString(Reliability r) {
  return r == Reliability::kReliable ? "reliable" : "best_effort";
}

std::string describe(const QosSpec& q) {
  return std::string(toString(q.reliability)) + ", keep-last " + std::to_string(q.depth) + ", " +
         (q.durability == Durability::kVolatile ? "volatile" : "transient_local");
}

}  // namespace drift::comms::dds
