#include "config/hal_can.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "config/section_parsers.hpp"

namespace drift::config {

using Range = MitRange;
using ReplyFormat = MitReplyFormat;

const char* toString(CanProtocol p) {
  return p == CanProtocol::kMit ? "mit" : "cia402";
}
const char* toString(CanFaultState s) {
  switch (s) {
    case CanFaultState::kDamp:
      return "damp";
    case CanFaultState::kDisable:
      return "disable";
    case CanFaultState::kHold:
      return "hold";
    case CanFaultState::kQuickStopThenHold:
      return "quick_stop_then_hold";
  }
  return "?";
}

namespace {

Range model(double p, double v, double t, double kp, double kd, ReplyFormat fmt) {
  Range r;
  r.p_min = -p;
  r.p_max = p;
  r.v_min = -v;
  r.v_max = v;
  r.t_min = -t;
  r.t_max = t;
  r.kp_max = kp;
  r.kd_max = kd;
  r.reply = fmt;
  return r;
}

}  // namespace

uint8_t mitReplyBytes(MitReplyFormat fmt) noexcept {
  return fmt == MitReplyFormat::kCheetah6 ? 6 : 8;
}

const std::vector<std::pair<std::string, Range>>& builtinMitModels() {
  // Ranges as documented by the vendors for their MIT mode (check them against your firmware);
  // the source of each row is cited in docs/can.md "Motor models".
  static const std::vector<std::pair<std::string, Range>> models = {
      {"mini-cheetah", model(12.5, 65.0, 18.0, 500.0, 5.0, ReplyFormat::kCheetah6)},
      {"ak80-9", model(12.5, 50.0, 18.0, 500.0, 5.0, ReplyFormat::kCheetah6)},
      {"ak70-10", model(12.5, 50.0, 24.8, 500.0, 5.0, ReplyFormat::kCheetah6)},
      {"ak10-9", model(12.5, 50.0, 65.0, 500.0, 5.0, ReplyFormat::kCheetah6)},
      {"cubemars-ak80-64", model(12.5, 8.0, 144.0, 500.0, 5.0, ReplyFormat::kCubeMars8)},
      {"dm4310", model(12.5, 30.0, 10.0, 500.0, 5.0, ReplyFormat::kDamiao8)},
      {"dm8009", model(12.5, 45.0, 54.0, 500.0, 5.0, ReplyFormat::kDamiao8)},
  };
  return models;
}

uint32_t classicFrameBits(uint8_t n) {
  // SOF..EOF + IFS = 47 bits of overhead for an 11-bit id; up to one stuff bit per 4 bits of the
  // 34 + 8n stuffable bits.
  const uint32_t data = 8U * n;
  return 47U + data + (34U + data - 1U) / 4U;
}

std::vector<BusLoad> computeBusLoad(const CanHalConfig& c) {
  std::vector<BusLoad> out(c.buses.size());
  std::vector<bool> has_sync(c.buses.size(), false);
  for (const auto& m : c.motors) {
    BusLoad& b = out[m.bus];
    if (m.protocol == CanProtocol::kMit) {
      const uint8_t reply = mitReplyBytes(m.range.reply);
      b.frames_per_s += 2.0 * c.motor_hz;
      b.bits_per_s += c.motor_hz * (classicFrameBits(8) + classicFrameBits(reply));
    } else {
      b.frames_per_s += 3.0 * c.motor_hz + 10.0;  // RPDO1, TPDO1, TPDO2; heartbeat at 10 Hz
      b.bits_per_s += c.motor_hz * 3.0 * classicFrameBits(6) + 10.0 * classicFrameBits(1);
      has_sync[m.bus] = true;
    }
  }
  for (size_t i = 0; i < out.size(); ++i) {
    if (has_sync[i]) {
      out[i].frames_per_s += c.motor_hz;
      out[i].bits_per_s += c.motor_hz * classicFrameBits(0);
    }
    out[i].load = out[i].bits_per_s / c.buses[i].bitrate;
  }
  return out;
}

namespace {

Range parseModel(YamlNode n) {
  Range r;
  const auto fmt = n.getEnumOr("reply", {"cheetah6", "cubemars8", "damiao8"}, "cheetah6");
  r.reply = fmt == "cheetah6"    ? ReplyFormat::kCheetah6
            : fmt == "cubemars8" ? ReplyFormat::kCubeMars8
                                 : ReplyFormat::kDamiao8;
  auto sym = [&n](const std::string& key) {
    const double v = n.get<double>(key);
    require(v > 0.0 && v < 1e6, n.child(key), "must be in (0, 1e6)");
    return v;
  };
  const double p = sym("p_max"), v = sym("v_max"), t = sym("t_max");
  const double kp = sym("kp_max"), kd = sym("kd_max");
  r = model(p, v, t, kp, kd, r.reply);
  r.temp_warn_c = n.getOr<double>("temp_warn_c", r.temp_warn_c);
  r.temp_fault_c = n.getOr<double>("temp_fault_c", r.temp_fault_c);
  require(r.temp_fault_c > r.temp_warn_c && r.temp_fault_c <= 200.0, n.childOr("temp_fault_c"),
          "must be above temp_warn_c and at most 200 degC");
  n.finish();
  return r;
}

CanBusConfig parseBus(YamlNode n) {
  CanBusConfig b;
  b.name = n.get<std::string>("name");
  require(!b.name.empty() && b.name.size() <= 32 && b.name.find(' ') == std::string::npos,
          n.child("name"), "bus name must be 1..32 characters without spaces");
  b.interface = n.get<std::string>("interface");
  require(!b.interface.empty(), n.child("interface"), "must not be empty");
  b.bitrate = n.getOr<uint32_t>("bitrate", b.bitrate);
  require(b.bitrate >= 10'000 && b.bitrate <= 1'000'000, n.childOr("bitrate"),
          "classic CAN bitrate must be in [10000, 1000000] bit/s");
  b.fd = n.getOr<bool>("fd", b.fd);
  b.max_load = n.getOr<double>("max_load", b.max_load);
  require(b.max_load > 0.0 && b.max_load <= 1.0, n.childOr("max_load"), "must be in (0, 1]");
  n.finish();
  return b;
}

}  // namespace

CanHalConfig parseCanHal(YamlNode n, const Config& cfg) {
  CanHalConfig c;
  c.motor_hz = cfg.rates.motorHz();
  if (!n.isMap()) n.fail("must be a map");
  const double reply_timeout_ms = n.getOr<double>("reply_timeout_ms", 10.0);
  require(reply_timeout_ms >= 1.0 && reply_timeout_ms <= 10'000.0, n.childOr("reply_timeout_ms"),
          "must be in [1, 10000] ms");
  require(reply_timeout_ms * 1e-3 >= 2.0 / c.motor_hz, n.childOr("reply_timeout_ms"),
          "must cover at least two motor periods at the motor rate");
  c.bringup_timeout_s = n.getOr<double>("bringup_timeout_ms", 1000.0) * 1e-3;
  require(c.bringup_timeout_s >= 0.01 && c.bringup_timeout_s <= 60.0,
          n.childOr("bringup_timeout_ms"), "must be in [10, 60000] ms");
  const auto fs =
      n.getEnumOr("fault_state", {"damp", "disable", "hold", "quick_stop_then_hold"}, "damp");
  c.fault_state = fs == "damp"      ? CanFaultState::kDamp
                  : fs == "disable" ? CanFaultState::kDisable
                  : fs == "hold"    ? CanFaultState::kHold
                                    : CanFaultState::kQuickStopThenHold;
  c.fault_reset_on_start = n.getOr<bool>("fault_reset_on_start", false);
  c.max_position_step = n.getOr<double>("max_position_step", c.max_position_step);
  require(c.max_position_step > 0.0 && c.max_position_step <= 10.0, n.childOr("max_position_step"),
          "must be in (0, 10] rad");
  c.keepalive_s = n.getOr<double>("keepalive_ms", 1e3 / c.motor_hz) * 1e-3;
  require(c.keepalive_s >= 0.0 && c.keepalive_s <= 0.1, n.childOr("keepalive_ms"),
          "must be in [0, 100] ms (0 = no keep-alive between bring-up and the first tick)");
  if (YamlNode qs = n.childOr("quick_stop"); !qs.isNull()) {
    c.quick_stop.standstill_velocity =
        qs.getOr<double>("standstill_velocity", c.quick_stop.standstill_velocity);
    require(c.quick_stop.standstill_velocity > 0.0, qs.childOr("standstill_velocity"),
            "must be > 0 rad/s");
    c.quick_stop.timeout_s = qs.getOr<double>("timeout_ms", c.quick_stop.timeout_s * 1e3) * 1e-3;
    require(c.quick_stop.timeout_s >= 0.01 && c.quick_stop.timeout_s <= 60.0,
            qs.childOr("timeout_ms"), "must be in [10, 60000] ms");
    qs.finish();
  }
  if (YamlNode se = n.childOr("stuck_encoder"); !se.isNull()) {
    c.stuck_encoder.motion = se.getOr<double>("motion", c.stuck_encoder.motion);
    require(c.stuck_encoder.motion >= 0.0, se.childOr("motion"), "must be >= 0 rad (0 = off)");
    c.stuck_encoder.time_s = se.getOr<double>("time_ms", c.stuck_encoder.time_s * 1e3) * 1e-3;
    require(c.stuck_encoder.time_s >= 0.002 && c.stuck_encoder.time_s <= 10.0,
            se.childOr("time_ms"), "must be in [2, 10000] ms");
    se.finish();
  }
  c.damp_kd = n.getOr<double>("damp_kd", c.damp_kd);
  require(c.damp_kd >= 0.0, n.childOr("damp_kd"), "must be >= 0");
  const auto bo = n.getEnumOr("bus_off_recovery", {"latch", "restart"}, "latch");
  c.bus_off_recovery = bo == "latch" ? BusOffRecovery::kLatch : BusOffRecovery::kRestart;
  c.error_passive_is_fault = n.getEnumOr("error_passive", {"fault", "warn"}, "fault") == "fault";
  c.frame_log = cfg.resolvePath(n.getOr<std::string>("frame_log", ""));
  if (YamlNode fb = n.childOr("feedback"); !fb.isNull()) {
    c.feedback.position_margin = fb.getOr<double>("position_margin", c.feedback.position_margin);
    require(c.feedback.position_margin >= 0.0 && c.feedback.position_margin <= 10.0,
            fb.childOr("position_margin"), "must be in [0, 10] rad");
    c.feedback.velocity_factor = fb.getOr<double>("velocity_factor", c.feedback.velocity_factor);
    require(c.feedback.velocity_factor >= 1.0 && c.feedback.velocity_factor <= 100.0,
            fb.childOr("velocity_factor"), "must be in [1, 100]");
    fb.finish();
  }

  std::map<std::string, Range> models(builtinMitModels().begin(), builtinMitModels().end());
  YamlNode mn = n.childOr("models");
  if (!mn.isNull()) {
    for (const auto& k : mn.keys())
      models[k] = parseModel(mn.child(k));
    mn.finish();
  }

  YamlNode bn = n.child("buses");
  const auto belems = bn.elements();
  require(!belems.empty() && belems.size() <= kMaxCanBuses, bn,
          "between 1 and " + std::to_string(kMaxCanBuses) + " buses are supported");
  std::map<std::string, uint32_t> bus_index;
  std::set<std::string> ifaces;
  for (const auto& e : belems) {
    c.buses.push_back(parseBus(e));
    require(bus_index.emplace(c.buses.back().name, c.buses.size() - 1).second, e,
            "duplicate bus name '" + c.buses.back().name + "'");
    require(ifaces.insert(c.buses.back().interface).second, e,
            "interface '" + c.buses.back().interface + "' is used by two buses");
  }

  std::map<std::string, uint32_t> joint_index;
  for (uint32_t i = 0; i < cfg.robot.joints.size(); ++i)
    joint_index[cfg.robot.joints[i].name] = i;
  std::set<uint32_t> mapped;
  std::set<std::pair<uint32_t, uint32_t>> ids;  // (bus, id) per protocol family
  YamlNode motors = n.child("motors");
  for (YamlNode m : motors.elements()) {
    CanMotorConfig mc;
    mc.joint = m.get<std::string>("joint");
    const auto ji = joint_index.find(mc.joint);
    require(ji != joint_index.end(), m.child("joint"), "no robot joint named '" + mc.joint + "'");
    mc.joint_index = ji->second;
    require(mapped.insert(mc.joint_index).second, m.child("joint"),
            "joint '" + mc.joint + "' is mapped to two motors");
    const auto bus = m.get<std::string>("bus");
    const auto bi = bus_index.find(bus);
    require(bi != bus_index.end(), m.child("bus"), "no bus named '" + bus + "' in hal.can.buses");
    mc.bus = bi->second;
    const auto proto = m.getEnum("protocol", {"mit", "cia402"});
    mc.protocol = proto == "mit" ? CanProtocol::kMit : CanProtocol::kCia402;
    mc.id = m.get<uint32_t>("id");
    mc.direction = m.getOr<int>("direction", 1);
    require(mc.direction == 1 || mc.direction == -1, m.childOr("direction"), "must be 1 or -1");
    mc.zero_offset = m.getOr<double>("zero_offset", 0.0);
    mc.gear_ratio = m.getOr<double>("gear_ratio", 1.0);
    require(mc.gear_ratio > 0.0 && mc.gear_ratio <= 1000.0, m.childOr("gear_ratio"),
            "must be in (0, 1000]");
    mc.reply_timeout_s = m.getOr<double>("reply_timeout_ms", reply_timeout_ms) * 1e-3;
    require(mc.reply_timeout_s * c.motor_hz >= 2.0, m.childOr("reply_timeout_ms"),
            "must cover at least two motor periods");
    const auto& joint = cfg.robot.joints[mc.joint_index];
    if (mc.protocol == CanProtocol::kMit) {
      require(mc.id >= 1 && mc.id <= 0x7FF, m.child("id"), "MIT motor id must be in [1, 0x7FF]");
      mc.model = m.get<std::string>("model");
      const auto mi = models.find(mc.model);
      if (mi == models.end()) {
        std::string list;
        for (const auto& kv : models)
          list += (list.empty() ? "" : ", ") + kv.first;
        m.child("model").fail("unknown motor model '" + mc.model + "' (known: " + list +
                              "; add it under hal.can.models)");
      }
      mc.range = mi->second;
      const bool damiao = mc.range.reply == ReplyFormat::kDamiao8;
      if (damiao) {
        require(mc.id <= 15, m.child("id"), "Damiao replies carry a 4-bit id: must be in [1, 15]");
      }
      // Cheetah-firmware and CubeMars motors answer on id 0 (Ben Katz's CAN_MASTER); Damiao's
      // manual says never to set the Master ID to 0x00, its examples use CAN ID + 0x10.
      mc.reply_id = m.getOr<uint32_t>("reply_id", damiao ? mc.id + 0x10 : 0);
      require(mc.reply_id <= 0x7FF, m.childOr("reply_id"), "must be an 11-bit id");
      require(!damiao || mc.reply_id != 0, m.childOr("reply_id"),
              "Damiao motors must not use Master ID 0x00 (Damiao manual); default is id + 0x10");
      mc.zero_on_start = m.getOr<bool>("zero_on_start", false);
      // The joint's limits must be representable by the model, or saturation would silently
      // cut the commanded range.
      const double g = mc.gear_ratio;
      const double pa = mc.direction * g * joint.position_min + mc.zero_offset;
      const double pb = mc.direction * g * joint.position_max + mc.zero_offset;
      require(std::min(pa, pb) >= mc.range.p_min && std::max(pa, pb) <= mc.range.p_max, m,
              "joint '" + mc.joint + "' position limits map outside the position range of model '" +
                  mc.model + "' (+-" + std::to_string(mc.range.p_max) + " rad at the motor)");
      require(joint.effort_max / g <= mc.range.t_max * (1.0 + 1e-9), m,
              "joint '" + mc.joint + "' effort_limit exceeds the torque range of model '" +
                  mc.model + "'");
      require(ids.insert({mc.bus, mc.id}).second, m.child("id"),
              "id " + std::to_string(mc.id) + " is used twice on bus '" + bus + "'");
    } else {
      require(mc.id >= 1 && mc.id <= 127, m.child("id"), "CANopen node id must be in [1, 127]");
      mc.counts_per_rad = m.get<double>("counts_per_rad");
      require(mc.counts_per_rad > 0.0 && mc.counts_per_rad <= 1e7, m.child("counts_per_rad"),
              "must be in (0, 1e7]");
      mc.heartbeat_timeout_s = m.getOr<double>("heartbeat_timeout_ms", 300.0) * 1e-3;
      require(mc.heartbeat_timeout_s >= 0.0, m.childOr("heartbeat_timeout_ms"),
              "must be >= 0 (0 = not monitored)");
      const double lim = std::max(std::abs(joint.position_min), std::abs(joint.position_max));
      require((mc.gear_ratio * lim + std::abs(mc.zero_offset)) * mc.counts_per_rad < 2.0e9, m,
              "joint '" + mc.joint + "' position range overflows the drive's 32-bit counts");
      require(ids.insert({mc.bus, 0x10000U + mc.id}).second, m.child("id"),
              "node id " + std::to_string(mc.id) + " is used twice on bus '" + bus + "'");
    }
    m.finish();
    c.motors.push_back(mc);
  }
  for (uint32_t i = 0; i < cfg.robot.joints.size(); ++i) {
    require(mapped.count(i) == 1, motors,
            "robot joint '" + cfg.robot.joints[i].name + "' has no motor in hal.can.motors");
  }
  n.finish();

  const auto loads = computeBusLoad(c);
  for (size_t i = 0; i < loads.size(); ++i) {
    if (loads[i].load > c.buses[i].max_load) {
      std::ostringstream os;
      os.setf(std::ios::fixed);
      os.precision(0);
      os << "bus '" << c.buses[i].name << "' ("
         << c.buses[i].interface << ") is over capacity: " << loads[i].frames_per_s
         << " frames/s at " << c.motor_hz << " Hz need " << loads[i].bits_per_s / 1e3
         << " kbit/s = ";
      os.precision(1);
      os << 100.0 * loads[i].load << "% of " << c.buses[i].bitrate / 1000 << " kbit/s (max_load "
         << 100.0 * c.buses[i].max_load << "%); move motors to another bus or lower the motor rate";
      belems[i].fail(os.str());
    }
  }
  return c;
}

}  // namespace drift::config
