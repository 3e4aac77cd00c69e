#include "config/config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "config/section_parsers.hpp"
#include "config/yaml_load.hpp"

namespace drift::config {

int64_t RatesConfig::tickPeriodNs() const {
  return static_cast<int64_t>(std::llround(1e9 / motorHz()));
}

std::string Config::resolvePath(const std::string& p) const {
  namespace fs = std::filesystem;
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(file).parent_path() / p).lexically_normal().string();
}

namespace {

JointConfig parseJoint(YamlNode n) {
  JointConfig j;
  j.name = n.get<std::string>("name");
  require(!j.name.empty(), n, "joint name must not be empty");
  const auto limits = n.get<std::vector<double>>("position_limits");
  if (limits.size() != 2) n.child("position_limits").fail("expected [min, max]");
  j.position_min = limits[0];
  j.position_max = limits[1];
  require(j.position_min < j.position_max, n.child("position_limits"), "min must be below max");
  j.velocity_max = n.get<double>("velocity_limit");
  require(j.velocity_max > 0.0, n.child("velocity_limit"), "must be > 0");
  j.acceleration_max = n.getOr<double>("acceleration_limit", 0.0);
  require(j.acceleration_max >= 0.0, n.childOr("acceleration_limit"), "must be >= 0 (0 = off)");
  j.effort_max = n.get<double>("effort_limit");
  require(j.effort_max > 0.0, n.child("effort_limit"), "must be > 0");
  j.kp = n.get<double>("kp");
  require(j.kp >= 0.0, n.child("kp"), "must be >= 0");
  j.kd = n.get<double>("kd");
  require(j.kd >= 0.0, n.child("kd"), "must be >= 0");
  n.finish();
  return j;
}

RobotConfig parseRobot(YamlNode n) {
  RobotConfig r;
  r.name = n.getOr<std::string>("name", "robot");
  YamlNode joints = n.child("joints");
  const auto elems = joints.elements();
  require(!elems.empty(), joints, "at least one joint is required");
  require(elems.size() <= kMaxJoints, joints,
          "at most " + std::to_string(kMaxJoints) + " joints are supported");
  std::set<std::string> names;
  for (const auto& e : elems) {
    r.joints.push_back(parseJoint(e));
    require(names.insert(r.joints.back().name).second, e,
            "duplicate joint name '" + r.joints.back().name + "'");
  }
  n.finish();
  return r;
}

RatesConfig parseRates(YamlNode n) {
  RatesConfig r;
  r.action_hz = n.get<double>("action_hz");
  require(r.action_hz > 0.0 && r.action_hz <= 1000.0, n.child("action_hz"), "must be in (0, 1000]");
  r.ticks_per_step = n.get<uint32_t>("ticks_per_step");
  require(r.ticks_per_step >= 1 && r.ticks_per_step <= 1000, n.child("ticks_per_step"),
          "must be in [1, 1000]");
  require(r.motorHz() <= 10000.0, n, "motor rate action_hz * ticks_per_step must be <= 10 kHz");
  n.finish();
  return r;
}

// Every entry must be a CPU this machine has online: pinning to another fails at start-up
// (sched_setaffinity EINVAL), and --check-config must say so first.
std::vector<int> parseCpus(YamlNode& n, const std::string& key) {
  auto cpus = n.getOr<std::vector<int>>(key, {});
  if (cpus.empty()) return cpus;
  YamlNode list = n.child(key);
  const std::vector<int> online = onlineCpus();
  std::vector<int> missing;
  std::set<int> seen;
  for (int c : cpus) {
    require(seen.insert(c).second, list, "CPU " + std::to_string(c) + " is listed twice");
    if (std::find(online.begin(), online.end(), c) == online.end()) missing.push_back(c);
  }
  if (!missing.empty()) {
    std::string names;
    for (int c : missing)
      names += (names.empty() ? "" : ", ") + std::to_string(c);
    list.fail(std::string(missing.size() == 1 ? "CPU " : "CPUs ") + names +
              (missing.size() == 1 ? " does" : " do") +
              " not exist on this machine (online: " + describeCpus(online) + ")");
  }
  return cpus;
}

RtConfig parseRt(YamlNode n) {
  RtConfig r;
  if (n.isNull()) return r;
  r.priority = n.getOr<int>("priority", r.priority);
  if (n.has("priority")) {
    require(r.priority >= 1 && r.priority <= 99, n.child("priority"), "must be in [1, 99]");
  }
  r.cpus = parseCpus(n, "cpus");
  r.nonrt_cpus = parseCpus(n, "nonrt_cpus");
  r.enforce = n.getOr<bool>("enforce", r.enforce);
  r.lock_memory = n.getOr<bool>("lock_memory", r.lock_memory);
  r.stack_prefault_kib = n.getOr<uint32_t>("stack_prefault_kib", r.stack_prefault_kib);
  require(r.stack_prefault_kib <= 8192, n, "stack_prefault_kib must be <= 8192");
  n.finish();
  return r;
}

// One rule for queue.shm_name and the --shm-name override (LoadOptions::shm_name).
bool validShmName(const std::string& s) {
  return s.size() >= 2 && s.size() <= 200 && s[0] == '/' && s.find('/', 1) == std::string::npos;
}
constexpr const char* kShmNameRule =
    "must look like '/name' (one leading slash, no other, at most 200 chars)";

QueueConfig parseQueue(YamlNode n, size_t joints) {
  QueueConfig q;
  q.shm_name = n.getOr<std::string>("shm_name", q.shm_name);
  if (n.has("shm_name")) require(validShmName(q.shm_name), n.child("shm_name"), kShmNameRule);
  q.horizon = n.getOr<uint32_t>("horizon", q.horizon);
  require(q.horizon >= 2 && q.horizon <= 1024, n.childOr("horizon"),
          "horizon must be in [2, 1024]");
  q.dims = n.getOr<uint32_t>("dims", static_cast<uint32_t>(joints));
  require(q.dims == joints, n.childOr("dims"),
          "dims must equal the number of robot joints (" + std::to_string(joints) + ")");
  q.capacity = n.getOr<uint32_t>("capacity", q.capacity);
  require(q.capacity >= 4 && q.capacity <= 64, n.childOr("capacity"),
          "capacity must be in [4, 64] (the reader may hold 2 slots, the newest is a third)");
  q.mode = n.getOr<uint32_t>("mode", q.mode);
  require((q.mode & 0007U) == 0, n.childOr("mode"),
          "mode must not give world access (use 0600 or 0660 with a group)");
  require((q.mode & 0600U) == 0600U && (q.mode & ~0777U) == 0, n.childOr("mode"),
          "mode must give the owner read and write and contain only permission bits");
  q.group = n.getOr<std::string>("group", "");
  q.writer_lease_timeout_s = n.getOr<double>("writer_lease_timeout_s", q.writer_lease_timeout_s);
  require(q.writer_lease_timeout_s > 0.0, n.childOr("writer_lease_timeout_s"), "must be > 0");
  n.finish();
  return q;
}

ExecutorConfig parseExecutor(YamlNode n) {
  ExecutorConfig e;
  if (n.isNull()) return e;
  const auto interp = n.getEnumOr("interpolation", {"hold", "linear", "cubic"}, "linear");
  e.interpolation = interp == "hold"     ? Interpolation::kHold
                    : interp == "linear" ? Interpolation::kLinear
                                         : Interpolation::kCubic;
  const auto under = n.getEnumOr("underrun", {"hold", "decelerate", "damp"}, "decelerate");
  e.underrun = under == "hold"         ? UnderrunPolicy::kHold
               : under == "decelerate" ? UnderrunPolicy::kDecelerate
                                       : UnderrunPolicy::kDamp;
  e.decelerate_time_s = n.getOr<double>("decelerate_time_s", e.decelerate_time_s);
  require(e.decelerate_time_s > 0.0 && e.decelerate_time_s <= 10.0, n.childOr("decelerate_time_s"),
          "must be in (0, 10]");
  e.damp_kd = n.getOr<double>("damp_kd", e.damp_kd);
  require(e.damp_kd >= 0.0, n.childOr("damp_kd"), "must be >= 0");
  e.overrun_limit = n.getOr<uint32_t>("overrun_limit", e.overrun_limit);
  require(e.overrun_limit >= 1, n.childOr("overrun_limit"), "must be >= 1");
  e.reject_margin = n.getOr<double>("reject_margin", e.reject_margin);
  require(std::isfinite(e.reject_margin) && e.reject_margin >= 0.0, n.childOr("reject_margin"),
          "must be a finite value >= 0");
  e.reject_velocity_factor = n.getOr<double>("reject_velocity_factor", e.reject_velocity_factor);
  require(std::isfinite(e.reject_velocity_factor) && e.reject_velocity_factor >= 1.0,
          n.childOr("reject_velocity_factor"), "must be a finite value >= 1");
  const auto late = n.getEnumOr("late_chunk", {"accept", "reject"}, "accept");
  e.late_chunk = late == "accept" ? LateChunkPolicy::kAccept : LateChunkPolicy::kReject;
  const auto safe = n.getEnumOr("fault_state", {"hold", "damp"}, "hold");
  e.fault_state = safe == "hold" ? SafeState::kHold : SafeState::kDamp;
  const auto stop = n.getEnumOr("stop_mode", {"damp", "hold_then_damp"}, "damp");
  e.stop_mode = stop == "damp" ? StopMode::kDamp : StopMode::kHoldThenDamp;
  e.stop_hold_s = n.getOr<double>("stop_hold_s", e.stop_hold_s);
  require(std::isfinite(e.stop_hold_s) && e.stop_hold_s >= 0.0 && e.stop_hold_s <= 600.0,
          n.childOr("stop_hold_s"), "must be in [0, 600] s");
  e.max_tracking_error = n.getOr<double>("max_tracking_error", 0.0);
  require(e.max_tracking_error >= 0.0, n.childOr("max_tracking_error"), "must be >= 0 (0 = off)");
  n.finish();
  return e;
}

SimConfig parseSim(YamlNode n, const RobotConfig& robot) {
  SimConfig s;
  if (n.isNull()) return s;
  s.seed = n.getOr<uint64_t>("seed", s.seed);
  s.initial_position = n.getOr<std::vector<double>>("initial_position", {});
  if (!s.initial_position.empty()) {
    YamlNode c = n.child("initial_position");
    require(s.initial_position.size() == robot.joints.size(), c,
            "needs one value per joint (" + std::to_string(robot.joints.size()) + ")");
    for (size_t i = 0; i < s.initial_position.size(); ++i) {
      const auto& j = robot.joints[i];
      require(s.initial_position[i] >= j.position_min && s.initial_position[i] <= j.position_max, c,
              "value for joint '" + j.name + "' is outside its position limits");
    }
  }
  s.inertia = n.getOr<double>("inertia", s.inertia);
  require(s.inertia > 0.0, n.childOr("inertia"), "must be > 0");
  s.damping = n.getOr<double>("damping", s.damping);
  require(s.damping >= 0.0, n.childOr("damping"), "must be >= 0");
  s.coulomb_friction = n.getOr<double>("coulomb_friction", s.coulomb_friction);
  require(s.coulomb_friction >= 0.0, n.childOr("coulomb_friction"), "must be >= 0");
  s.position_noise = n.getOr<double>("position_noise", s.position_noise);
  s.velocity_noise = n.getOr<double>("velocity_noise", s.velocity_noise);
  require(s.position_noise >= 0.0 && s.velocity_noise >= 0.0, n, "noise must be >= 0");
  s.command_latency_ticks = n.getOr<uint32_t>("command_latency_ticks", 0);
  require(s.command_latency_ticks <= 1000, n.childOr("command_latency_ticks"), "must be <= 1000");
  s.substeps = n.getOr<uint32_t>("substeps", s.substeps);
  require(s.substeps >= 1 && s.substeps <= 100, n.childOr("substeps"), "must be in [1, 100]");
  n.finish();
  return s;
}

HalConfig parseHal(YamlNode n, const Config& cfg) {
  HalConfig h;
  h.type = n.getEnum("type", {"sim", "can", "dds", "mujoco"});
  h.sim = parseSim(n.childOr("sim"), cfg.robot);
  YamlNode can = n.childOr("can");
  if (!can.isNull()) h.can = parseCanHal(can, cfg);
  YamlNode dds = n.childOr("dds");
  if (!dds.isNull()) h.dds = parseDdsHal(dds, cfg);
  YamlNode mj = n.childOr("mujoco");
  if (!mj.isNull()) h.mujoco = parseMujocoHal(mj, cfg);
  if (h.type == "mujoco" && !h.mujoco) {
    n.fail("hal.type is 'mujoco' but there is no hal.mujoco section");
  }
  if (h.type == "can" && !h.can) n.fail("hal.type is 'can' but there is no hal.can section");
  if (h.type == "dds" && !h.dds) n.fail("hal.type is 'dds' but there is no hal.dds section");
  n.finish();
  return h;
}

PolicyConfig parsePolicy(YamlNode n, const Config& cfg, bool has_cameras) {
  PolicyConfig p;
  p.source = n.getEnum("source", {"trajectory", "builtin", "external", "mujoco_expert"});
  p.mujoco_expert = parseMujocoExpert(n.childOr("mujoco_expert"), cfg);
  if (p.source == "mujoco_expert" && cfg.hal.type != "mujoco") {
    n.child("source").fail(
        "'mujoco_expert' plans from the MuJoCo scene's ground truth: it needs hal.type mujoco");
  }
  YamlNode t = n.childOr("trajectory");
  if (!t.isNull()) {
    p.trajectory.file = t.get<std::string>("file");
    p.trajectory.loop = t.getOr<bool>("loop", true);
    p.trajectory.approach_time_s = t.getOr<double>("approach_time_s", 1.0);
    require(p.trajectory.approach_time_s >= 0.0, t.childOr("approach_time_s"), "must be >= 0");
    p.trajectory.republish_rows = t.getOr<uint32_t>("republish_rows", 0);
    require(p.trajectory.republish_rows < cfg.queue.horizon, t.childOr("republish_rows"),
            "must be below queue.horizon (" + std::to_string(cfg.queue.horizon) + ")");
    t.finish();
  } else if (p.source == "trajectory") {
    n.fail("policy.source is 'trajectory' but there is no policy.trajectory section");
  }
  p.features = parseFeatures(n.childOr("features"), cfg, has_cameras);
  YamlNode builtin = n.childOr("builtin");
  if (!builtin.isNull()) p.builtin = parsePolicyBuiltin(builtin, cfg, p.features);
  if (p.source == "builtin" && !p.builtin) {
    n.fail("policy.source is 'builtin' but there is no policy.builtin section");
  }
  YamlNode external = n.childOr("external");
  if (!external.isNull()) p.external = parsePolicyExternal(external);
  n.finish();
  return p;
}

// The observation board holds one RGB image size for every camera.
void checkCamerasForBoards(const YamlNode& list, const std::vector<CameraConfig>& cams) {
  const auto elems = list.elements();
  for (size_t i = 0; i < cams.size(); ++i) {
    YamlNode e = elems[i];
    const auto& p = cams[i].preprocess;
    if (p.width != cams[0].preprocess.width || p.height != cams[0].preprocess.height) {
      (e.has("preprocess") ? e.child("preprocess") : e)
          .fail("camera '" + cams[i].name + "' has another preprocess size than '" + cams[0].name +
                "': the observation board holds one size for all cameras");
    }
    if (!p.rgb) {
      e.child("preprocess").child("rgb").fail("must be true: the observation board holds RGB");
    }
  }
}

TelemetryConfig parseTelemetry(YamlNode n, const Config& cfg) {
  TelemetryConfig t;
  if (n.isNull()) return t;
  t.status_period_s = n.getOr<double>("status_period_s", t.status_period_s);
  require(t.status_period_s > 0.0, n.childOr("status_period_s"), "must be > 0");
  t.delay_log = n.getOr<uint32_t>("delay_log", t.delay_log);
  if (YamlNode dds = n.childOr("dds"); !dds.isNull()) t.dds = parseDdsTelemetry(dds, cfg);
  n.finish();
  return t;
}

LoggingConfig parseLogging(YamlNode n) {
  LoggingConfig l;
  if (n.isNull()) return l;
  const auto level = n.getEnumOr("level", {"debug", "info", "warning", "error"}, "info");
  l.level = level == "debug"     ? LogLevelSetting::kDebug
            : level == "info"    ? LogLevelSetting::kInfo
            : level == "warning" ? LogLevelSetting::kWarning
                                 : LogLevelSetting::kError;
  n.finish();
  return l;
}

RecordingConfig parseRecording(YamlNode n, const Config& c) {
  RecordingConfig r;
  if (n.isNull()) return r;
  r.enabled = n.getOr<bool>("enabled", r.enabled);
  r.dir = c.resolvePath(n.getOr<std::string>("dir", r.dir));
  require(!r.dir.empty(), n.childOr("dir"), "must not be empty");
  r.autostart = n.getOr<bool>("autostart", r.autostart);
  r.max_file_bytes = n.getOr<uint64_t>("max_file_bytes", r.max_file_bytes);
  require(r.max_file_bytes >= (1U << 20), n.childOr("max_file_bytes"), "must be >= 1 MiB");
  r.max_dir_bytes = n.getOr<uint64_t>("max_dir_bytes", r.max_dir_bytes);
  require(r.max_dir_bytes >= r.max_file_bytes, n.childOr("max_dir_bytes"),
          "must be >= recording.max_file_bytes");
  r.compression = n.getEnumOr("compression", {"zstd", "none"}, "zstd");
  r.chunk_bytes = n.getOr<uint64_t>("chunk_bytes", r.chunk_bytes);
  require(r.chunk_bytes >= 4096 && r.chunk_bytes <= (64U << 20), n.childOr("chunk_bytes"),
          "must be in [4096, 64 MiB]");
  r.ring_ticks = n.getOr<uint32_t>("ring_ticks", r.ring_ticks);
  require(r.ring_ticks >= 64 && r.ring_ticks <= (1U << 20), n.childOr("ring_ticks"),
          "must be in [64, 1048576]");
  r.ring_chunks = n.getOr<uint32_t>("ring_chunks", r.ring_chunks);
  require(r.ring_chunks >= 4 && r.ring_chunks <= 4096, n.childOr("ring_chunks"),
          "must be in [4, 4096]");
  if (YamlNode cam = n.childOr("cameras"); !cam.isNull()) {
    r.cameras_enabled = cam.getOr<bool>("enabled", r.cameras_enabled);
    r.jpeg_quality = cam.getOr<int>("jpeg_quality", r.jpeg_quality);
    require(r.jpeg_quality >= 1 && r.jpeg_quality <= 100, cam.childOr("jpeg_quality"),
            "must be in [1, 100]");
    r.cameras_max_fps = cam.getOr<double>("max_fps", r.cameras_max_fps);
    require(r.cameras_max_fps >= 0.0 && r.cameras_max_fps <= 1000.0, cam.childOr("max_fps"),
            "must be in [0, 1000] (0 = every frame)");
    cam.finish();
  }
  n.finish();
  return r;
}

Config parseRoot(const YAML::Node& root, const std::string& file, const LoadOptions& opts) {
  YamlNode n(root, "", file);
  if (!root.IsMap()) n.fail("the config must be a YAML map");
  Config c;
  c.file = file;
  c.key_values = flattenKeys(root);
  c.robot = parseRobot(n.child("robot"));
  c.rates = parseRates(n.child("rates"));
  c.rt = parseRt(n.childOr("rt"));
  c.queue = parseQueue(n.child("queue"), c.robot.joints.size());
  if (!opts.shm_name.empty()) {
    if (!validShmName(opts.shm_name)) {
      throw ConfigError("--shm-name '" + opts.shm_name + "' " + kShmNameRule);
    }
    c.queue.shm_name = opts.shm_name;
  }
  require(c.queue.horizon * 1.0 / c.rates.action_hz >= 0.04, n.child("queue"),
          "the chunk horizon must cover at least 40 ms");
  c.executor = parseExecutor(n.childOr("executor"));
  c.rates.sim_speed = opts.sim_speed;
  c.hal = parseHal(n.child("hal"), c);
  if (c.rates.sim_speed != 1.0 && c.hal.type != "sim" && c.hal.type != "mujoco") {
    throw ConfigError("--sim-speed " + std::to_string(c.rates.sim_speed) + ": hal.type '" +
                      c.hal.type + "' runs in real time (only sim and mujoco advance per tick)");
  }
  c.cameras = parseCameras(n.childOr("cameras"), c);
  c.policy = parsePolicy(n.child("policy"), c, !c.cameras.empty());
  if (c.policy.features.usesBoards()) checkCamerasForBoards(n.child("cameras"), c.cameras);
  c.telemetry = parseTelemetry(n.childOr("telemetry"), c);
  c.logging = parseLogging(n.childOr("logging"));
  c.recording = parseRecording(n.childOr("recording"), c);
  n.finish();
  return c;
}

}  // namespace

Result<Config> parseConfig(const std::string& yaml_text, const std::string& name,
                           const LoadOptions& opts) {
  try {
    const YAML::Node root = loadSingleDocument(yaml_text, name);
    return parseRoot(root, name, opts);
  } catch (const ConfigError& e) {
    return makeError(e.what());
  } catch (const YAML::Exception& e) {
    // yaml-cpp's own syntax errors carry the mark (0-based); print it 1-based.
    std::ostringstream os;
    os << name << ":" << (e.mark.line + 1) << ":" << (e.mark.column + 1)
       << ": YAML syntax error: " << e.msg;
    return makeError(os.str());
  }
}

Result<Config> loadConfig(const std::string& path, const LoadOptions& opts) {
  auto text = readConfigFile(path);
  if (!text) return makeError(text.error());
  const std::string abs = std::filesystem::absolute(path).lexically_normal().string();
  return parseConfig(text.value(), abs, opts);
}

const char* toString(Interpolation v) {
  switch (v) {
    case Interpolation::kHold:
      return "hold";
    case Interpolation::kLinear:
      return "linear";
    case Interpolation::kCubic:
      return "cubic";
  }
  return "?";
}
const char* toString(UnderrunPolicy v) {
  switch (v) {
    case UnderrunPolicy::kHold:
      return "hold";
    case UnderrunPolicy::kDecelerate:
      return "decelerate";
    case UnderrunPolicy::kDamp:
      return "damp";
  }
  return "?";
}
const char* toString(LateChunkPolicy v) {
  return v == LateChunkPolicy::kAccept ? "accept" : "reject";
}
const char* toString(StopMode v) {
  return v == StopMode::kDamp ? "damp" : "hold_then_damp";
}

const char* toString(SafeState v) {
  return v == SafeState::kHold ? "hold" : "damp";
}
const char* toString(LogLevelSetting v) {
  switch (v) {
    case LogLevelSetting::kDebug:
      return "debug";
    case LogLevelSetting::kInfo:
      return "info";
    case LogLevelSetting::kWarning:
      return "warning";
    case LogLevelSetting::kError:
      return "error";
  }
  return "?";
}

}  // namespace drift::config
