#include "config/hal_dds.hpp"

#include <algorithm>
#include <iterator>
#include <map>
#include <set>
#include <string_view>

#include "config/section_parsers.hpp"

namespace drift::config {

using QosProfile = DdsQosProfile;
using Reliability = DdsReliability;
using Durability = DdsDurability;

DdsQos defaultDdsQos(DdsQosProfile p) {
  switch (p) {
    case DdsQosProfile::kCommand:
    case DdsQosProfile::kState:
      return DdsQos{Reliability::kBestEffort, 1, Durability::kVolatile};
    case DdsQosProfile::kTelemetry:
      return DdsQos{Reliability::kReliable, 10, Durability::kVolatile};
  }
  return DdsQos{};
}

DdsQos parseDdsQos(YamlNode n, DdsQos base) {
  if (n.isNull()) return base;
  const auto rel =
      n.getEnumOr("reliability", {"best_effort", "reliable"},
                  base.reliability == Reliability::kReliable ? "reliable" : "best_effort");
  base.reliability = rel == "reliable" ? Reliability::kReliable : Reliability::kBestEffort;
  base.depth = n.getOr<uint32_t>("depth", base.depth);
  require(base.depth >= 1 && base.depth <= 1000, n.childOr("depth"), "must be in [1, 1000]");
  const auto dur =
      n.getEnumOr("durability", {"volatile", "transient_local"},
                  base.durability == Durability::kVolatile ? "volatile" : "transient_local");
  base.durability = dur == "volatile" ? Durability::kVolatile : Durability::kTransientLocal;
  n.finish();
  return base;
}

namespace {

std::string cycloneThreadList() {
  std::string s;
  for (const char* name : kCycloneThreadNames)
    s += (s.empty() ? "" : ", ") + std::string(name);
  return s;
}

// `hal.dds.threads.cyclone`: {Cyclone thread name: SCHED_FIFO priority (0 = normal)}.
std::map<std::string, int> parseCycloneThreads(YamlNode cy) {
  if (!cy.isMap()) {
    cy.fail("must be a map of Cyclone thread name to SCHED_FIFO priority (" + cycloneThreadList() +
            ")");
  }
  std::map<std::string, int> out;
  for (const auto& name : cy.keys()) {
    if (name == "recvUC" || name == "recvMC") {
      cy.child(name).fail("Cyclone 0.10 does not accept '" + name +
                          "' in its XML; the receive thread that delivers the state gets "
                          "hal.dds.threads.priority from the HAL itself");
    }
    const bool known =
        std::find_if(std::begin(kCycloneThreadNames), std::end(kCycloneThreadNames),
                     [&](const char* k) { return name == k; }) != std::end(kCycloneThreadNames);
    if (!known) {
      cy.child(name).fail("unknown Cyclone thread '" + name +
                          "' (Cyclone 0.10 names: " + cycloneThreadList() + ")");
    }
    const int prio = cy.get<int>(name);
    require(prio >= 0 && prio <= 99, cy.child(name), "must be in [0, 99] (0 = normal scheduling)");
    out[name] = prio;
  }
  cy.finish();
  return out;
}

}  // namespace

uint32_t motorSlots(WireProfileKind k) {
  switch (k) {
    case WireProfileKind::kUnitreeHg:
      return 35;
    case WireProfileKind::kUnitreeGo:
      return 20;
    default:
      return kMaxJoints;
  }
}

const char* toString(WireProfileKind k) {
  switch (k) {
    case WireProfileKind::kUnitreeHg:
      return "unitree_hg";
    case WireProfileKind::kUnitreeGo:
      return "unitree_go";
    case WireProfileKind::kRos2Control:
      return "ros2_control";
    case WireProfileKind::kDriftNative:
      return "drift_native";
  }
  return "?";
}

DdsHalConfig parseDdsHal(YamlNode n, const Config& cfg) {
  if (!n.isMap()) n.fail("must be a map");
  DdsHalConfig c;
  const auto prof =
      n.getEnum("profile", {"unitree_hg", "unitree_go", "ros2_control", "drift_native"});
  c.profile = prof == "unitree_hg"     ? WireProfileKind::kUnitreeHg
              : prof == "unitree_go"   ? WireProfileKind::kUnitreeGo
              : prof == "ros2_control" ? WireProfileKind::kRos2Control
                                       : WireProfileKind::kDriftNative;
  c.participant.domain_id = n.getOr<uint32_t>("domain_id", 0);
  require(c.participant.domain_id <= 230, n.childOr("domain_id"), "must be in [0, 230]");
  const auto xml = n.getOr<std::string>("cyclonedds_config", "");
  c.participant.config_file = cfg.resolvePath(xml);

  c.state_timeout_s = n.getOr<double>("state_timeout_ms", 100.0) / 1000.0;
  require(c.state_timeout_s > 0.0 && c.state_timeout_s <= 10.0, n.childOr("state_timeout_ms"),
          "must be in (0, 10000]");
  c.activate_timeout_s = n.getOr<double>("activate_timeout_s", c.activate_timeout_s);
  require(c.activate_timeout_s > 0.0, n.childOr("activate_timeout_s"), "must be > 0");
  c.command_ring = n.getOr<uint32_t>("command_ring", c.command_ring);
  require(c.command_ring >= 2 && c.command_ring <= 1024, n.childOr("command_ring"),
          "must be in [2, 1024]");
  c.write_from_rt = n.getOr<bool>("write_from_rt", c.write_from_rt);
  c.max_clock_jump_s = n.getOr<double>("max_clock_jump_ms", 100.0) / 1000.0;
  require(c.max_clock_jump_s > 0.0, n.childOr("max_clock_jump_ms"), "must be > 0");
  const auto fw = n.getEnumOr("foreign_command_writer", {"fault", "count"}, "fault");
  c.foreign_command_writer =
      fw == "fault" ? ForeignWriterPolicy::kFault : ForeignWriterPolicy::kCount;

  if (YamlNode fb = n.childOr("feedback"); !fb.isNull()) {
    auto& f = c.feedback;
    f.position_margin = fb.getOr<double>("position_margin", f.position_margin);
    require(f.position_margin >= 0.0 && f.position_margin <= 10.0, fb.childOr("position_margin"),
            "must be in [0, 10] rad");
    f.velocity_factor = fb.getOr<double>("velocity_factor", f.velocity_factor);
    require(f.velocity_factor >= 1.0 && f.velocity_factor <= 100.0, fb.childOr("velocity_factor"),
            "must be in [1, 100]");
    f.command_bound = fb.getOr<double>("command_bound", f.command_bound);
    require(f.command_bound > 0.0 && f.command_bound <= 10.0, fb.childOr("command_bound"),
            "must be in (0, 10] rad");
    f.recovery_s = fb.getOr<double>("recovery_ms", f.recovery_s * 1e3) * 1e-3;
    require(f.recovery_s >= 0.01 && f.recovery_s <= 10.0, fb.childOr("recovery_ms"),
            "must be in [10, 10000] ms");
    fb.finish();
  }
  if (n.has("state_interfaces")) {
    YamlNode si = n.child("state_interfaces");
    c.interfaces = DdsStateInterfaces{true, false, false};
    bool position = false;
    for (const auto& name : n.get<std::vector<std::string>>("state_interfaces")) {
      require(name == "position" || name == "velocity" || name == "effort", si,
              "unknown state interface '" + name + "' (position, velocity, effort)");
      position = position || name == "position";
      if (name == "velocity") c.interfaces.velocity = true;
      if (name == "effort") c.interfaces.effort = true;
    }
    require(position, si, "must include position (drift always uses it)");
  }
  c.threads.priority = std::max(1, cfg.rt.priority - 1);
  int cyclone_priority = -1;  // not given: derived from threads.priority
  std::map<std::string, int> cyclone_named;
  if (YamlNode th = n.childOr("threads"); !th.isNull()) {
    c.threads.priority = th.getOr<int>("priority", c.threads.priority);
    require(c.threads.priority >= 0 && c.threads.priority <= 99, th.childOr("priority"),
            "must be in [0, 99] (0 = SCHED_OTHER)");
    if (th.has("cpus")) {
      YamlNode cl = th.child("cpus");
      c.threads.cpus = th.get<std::vector<int>>("cpus");
      std::set<int> seen;
      for (int cpu : c.threads.cpus) {
        require(cpu >= 0 && cpu < 1024, cl, "CPU ids must be in [0, 1024)");
        require(seen.insert(cpu).second, cl, "CPU " + std::to_string(cpu) + " is listed twice");
      }
    }
    if (th.has("cyclone_priority")) {
      cyclone_priority = th.get<int>("cyclone_priority");
      require(cyclone_priority >= 0 && cyclone_priority <= 99, th.child("cyclone_priority"),
              "must be in [0, 99] (0 = Cyclone's threads keep normal scheduling)");
    }
    if (th.has("cyclone")) cyclone_named = parseCycloneThreads(th.child("cyclone"));
    th.finish();
  }
  if (cyclone_priority < 0) cyclone_priority = c.threads.priority > 1 ? c.threads.priority - 1 : 0;
  for (const char* name : kCycloneThreadNames) {
    int prio = 0;
    if (const auto it = cyclone_named.find(name); it != cyclone_named.end()) {
      prio = it->second;
    } else if (std::string_view(name) == "gc") {
      // Busy only while entities are deleted; FIFO 1 keeps it above the CPU hogs (a lock it
      // holds is never starved) and below every other RT thread.
      prio = cyclone_priority > 0 ? 1 : 0;
    } else if (std::string_view(name) != "fsm" && std::string_view(name) != "debmon") {
      prio = cyclone_priority;
    }
    if (prio > 0) c.threads.cyclone.push_back(DdsCycloneThread{name, prio});
  }

  // QoS: the defaults; ros2_control commands default to reliable because a reliable
  // reader (the controller's subscription) never matches a best-effort writer.
  c.command_qos = defaultDdsQos(QosProfile::kCommand);
  if (c.profile == WireProfileKind::kRos2Control)
    c.command_qos.reliability = Reliability::kReliable;
  c.state_qos = defaultDdsQos(QosProfile::kState);
  YamlNode qos = n.childOr("qos");
  if (!qos.isNull()) {
    c.command_qos = parseDdsQos(qos.childOr("command"), c.command_qos);
    c.state_qos = parseDdsQos(qos.childOr("state"), c.state_qos);
    qos.finish();
  }

  const size_t joints = cfg.robot.joints.size();
  YamlNode unitree = n.childOr("unitree");
  YamlNode ros2 = n.childOr("ros2");
  const bool is_unitree =
      c.profile == WireProfileKind::kUnitreeHg || c.profile == WireProfileKind::kUnitreeGo;
  if (!unitree.isNull() && !is_unitree) unitree.fail("only valid with a unitree_* profile");
  if (!ros2.isNull() && c.profile != WireProfileKind::kRos2Control) {
    ros2.fail("only valid with profile ros2_control");
  }
  if (is_unitree) {
    const uint32_t slots = motorSlots(c.profile);
    require(joints <= slots, n.child("profile"),
            "the robot has " + std::to_string(joints) + " joints but " + prof + " has " +
                std::to_string(slots) + " motor slots");
    for (uint32_t i = 0; i < joints; ++i)
      c.motor_index.push_back(i);
    if (!unitree.isNull()) {
      if (unitree.has("motor_index")) {
        const auto raw = unitree.get<std::vector<int>>("motor_index");
        YamlNode mi = unitree.child("motor_index");
        c.motor_index.clear();
        for (int m : raw) {
          require(m >= 0, mi, "motor slots must be >= 0");
          c.motor_index.push_back(static_cast<uint32_t>(m));
        }
        require(c.motor_index.size() == joints, mi,
                "needs one motor slot per robot joint (" + std::to_string(joints) + ")");
        std::set<uint32_t> seen;
        for (uint32_t m : c.motor_index) {
          require(m < slots, mi,
                  "motor slot " + std::to_string(m) + " is not below " + std::to_string(slots));
          require(seen.insert(m).second, mi, "motor slot " + std::to_string(m) + " is used twice");
        }
      }
      c.mode_pr = static_cast<uint8_t>(unitree.getOr<uint32_t>("mode_pr", 0));
      unitree.finish();
    }
  }
  if (c.profile == WireProfileKind::kRos2Control) {
    for (const auto& j : cfg.robot.joints)
      c.command_joints.push_back(j.name);
    if (!ros2.isNull()) {
      c.controller = ros2.getOr<std::string>("controller", c.controller);
      require(!c.controller.empty() && c.controller.find(' ') == std::string::npos,
              ros2.childOr("controller"), "must be a ROS 2 node name");
      if (ros2.has("command_joints")) {
        YamlNode cj = ros2.child("command_joints");
        c.command_joints = ros2.get<std::vector<std::string>>("command_joints");
        std::vector<std::string> a = c.command_joints, b;
        for (const auto& j : cfg.robot.joints)
          b.push_back(j.name);
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
        require(a == b, cj, "must list every robot joint exactly once (by name)");
      }
      ros2.finish();
    }
  }

  YamlNode topics = n.childOr("topics");
  switch (c.profile) {
    case WireProfileKind::kUnitreeHg:
    case WireProfileKind::kUnitreeGo:
      c.command_topic = "rt/lowcmd";
      c.state_topic = "rt/lowstate";
      break;
    case WireProfileKind::kRos2Control:
      c.command_topic = "rt/" + c.controller + "/commands";
      c.state_topic = "rt/joint_states";
      break;
    case WireProfileKind::kDriftNative:
      c.command_topic = "rt/drift/command";
      c.state_topic = "rt/drift/state";
      break;
  }
  if (!topics.isNull()) {
    c.command_topic = topics.getOr<std::string>("command", c.command_topic);
    c.state_topic = topics.getOr<std::string>("state", c.state_topic);
    require(c.command_topic != c.state_topic, topics, "command and state topics must differ");
    topics.finish();
  }
  n.finish();
  return c;
}

}  // namespace drift::config
