// The rate of driftd's DDS telemetry as a ROS 2 subscriber sees it: a real driftd (sim HAL,
// telemetry.dds at RATE Hz) for SECONDS, rt/diagnostics read over loopback with the reader IDL
// of tests/integration/diagnostics. Prints the achieved rate from the publisher's stamps, the
// interval distribution, and driftd's own count of skipped periods.
//   telemetry_rate_bench [RATE_HZ=20] [SECONDS=20]
#include <dds/dds.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "ros2_reader_msgs.h"
#include "tests/integration/ops/ops_support.hpp"

int main(int argc, char** argv) {
  using namespace drift::ops_test;
  const double rate = argc > 1 ? std::atof(argv[1]) : 20.0;
  const double seconds = argc > 2 ? std::atof(argv[2]) : 20.0;
  const uint32_t domain = 164;
  setenv("CYCLONEDDS_URI", "file://" DRIFT_DDS_LOOPBACK_XML, 1);
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  const dds_entity_t tp = dds_create_topic(pp, &diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                                           "rt/diagnostics", nullptr, nullptr);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
  const dds_entity_t rd = dds_create_reader(pp, tp, q, nullptr);
  dds_delete_qos(q);
  if (rd < 0) return 2;
  const std::string tel =
      "telemetry:\n  status_period_s: 1.0\n  dds:\n    domain_id: " + std::to_string(domain) +
      "\n    cyclonedds_config: " DRIFT_DDS_LOOPBACK_XML "\n    rate_hz: " + std::to_string(rate) +
      "\n";
  Daemon d("telemetry-rate", {{"telemetry:\n  status_period_s: 1.0\n", tel}});
  if (!d.waitMoving()) {
    std::fprintf(stderr, "driftd did not start:\n%s\n", d.log().c_str());
    return 1;
  }
  std::vector<int64_t> stamps;
  waitFor(
      [&] {
        void* buf[1] = {nullptr};
        dds_sample_info_t info;
        while (dds_take(rd, buf, &info, 1, 1) > 0) {
          if (info.valid_data) {
            const auto* m = static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(buf[0]);
            stamps.push_back(static_cast<int64_t>(m->header.stamp.sec) * 1'000'000'000LL +
                             m->header.stamp.nanosec);
          }
          dds_return_loan(rd, buf, 1);
        }
        return false;
      },
      seconds);
  d.stop(SIGTERM);
  dds_delete(pp);
  if (stamps.size() < 3) {
    std::fprintf(stderr, "only %zu samples\n", stamps.size());
    return 1;
  }
  std::vector<double> iv;
  for (size_t i = 1; i < stamps.size(); ++i)
    iv.push_back(static_cast<double>(stamps[i] - stamps[i - 1]) / 1e6);
  std::vector<double> s = iv;
  std::sort(s.begin(), s.end());
  const double span_s = static_cast<double>(stamps.back() - stamps.front()) / 1e9;
  std::printf(
      "configured %.1f Hz: %zu samples in %.2f s -> %.3f Hz; interval ms p50 %.3f p99 %.3f "
      "min %.3f max %.3f\n",
      rate, stamps.size(), span_s, static_cast<double>(iv.size()) / span_s, s[s.size() / 2],
      s[std::min(s.size() - 1, s.size() * 99 / 100)], s.front(), s.back());
  const std::string log = d.log();
  for (size_t at = log.find("telemetry.dds:"); at != std::string::npos;
       at = log.find("telemetry.dds:", at + 1)) {
    std::printf("%s\n", log.substr(at, log.find('\n', at) - at).c_str());
  }
  return 0;
}
