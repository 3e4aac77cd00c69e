#pragma once
// Typed configuration of one driftd instance, loaded from one YAML file.
// See config/sim.yaml for a complete, commented example and docs/config.md for every key.

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/limits.hpp"
#include "base/result.hpp"
#include "config/cameras.hpp"
#include "config/features.hpp"
#include "config/hal_can.hpp"
#include "config/hal_dds.hpp"
#include "config/hal_mujoco.hpp"
#include "config/policy_builtin.hpp"
#include "config/telemetry_dds.hpp"

namespace drift::config {

inline constexpr uint32_t kMaxJoints = base::kMaxJoints;  // fixed capacity of state/command arrays

struct JointConfig {
  std::string name;
  double position_min = 0.0;  // rad (or m for prismatic joints)
  double position_max = 0.0;
  double velocity_max = 0.0;      // rad/s, > 0
  double acceleration_max = 0.0;  // rad/s^2, 0 = no acceleration limit
  double effort_max = 0.0;        // Nm, > 0
  double kp = 0.0;                // position gain sent with every command
  double kd = 0.0;                // velocity gain sent with every command
};

struct RobotConfig {
  std::string name;
  std::vector<JointConfig> joints;
};

struct RatesConfig {
  double action_hz = 50.0;       // action steps per second (one chunk row per step)
  uint32_t ticks_per_step = 20;  // executor ticks per action step (r)
  // Simulated seconds per wall second (driftd --sim-speed; not a YAML key): the RT loop's period
  // is tickPeriodNs() / sim_speed. Only for HALs whose time advances per tick (sim, mujoco).
  // `--sim-speed max` is +infinity: no deadlines at all (rt/rt_loop.hpp).
  double sim_speed = 1.0;
  bool simMax() const { return std::isinf(sim_speed); }
  double motorHz() const { return action_hz * ticks_per_step; }
  int64_t tickPeriodNs() const;
};

struct RtConfig {
  int priority = 80;            // SCHED_FIFO priority of the executor, 1..99
  std::vector<int> cpus;        // executor CPU affinity; empty = no pinning
  std::vector<int> nonrt_cpus;  // CPUs for every other thread of driftd; empty = all
  bool enforce = false;         // fail at start if RT scheduling / mlock cannot be had
  bool lock_memory = true;      // mlockall(MCL_CURRENT | MCL_FUTURE)
  uint32_t stack_prefault_kib = 256;
};

struct QueueConfig {
  std::string shm_name = "/driftd";  // POSIX shm name, starts with '/'
  uint32_t horizon = 40;             // H: max rows per chunk
  uint32_t dims = 0;                 // D: coordinates per row (= joint count)
  uint32_t capacity = 4;             // chunk slots; >= 4 (see docs/queue.md)
  uint32_t mode = 0600;              // shm permission bits (no world access allowed)
  std::string group;                 // optional group owning the segment
  double writer_lease_timeout_s = 1.0;
};

enum class Interpolation : uint8_t { kHold, kLinear, kCubic };
enum class UnderrunPolicy : uint8_t { kHold, kDecelerate, kDamp };
enum class LateChunkPolicy : uint8_t { kAccept, kReject };
enum class SafeState : uint8_t { kHold, kDamp };
// What the safe stop (SIGTERM, systemctl stop, --duration) ends in once the executor stands
// still: kDamp deactivates the HAL at once (damping, then motors off: a gravity-loaded joint
// sinks), kHoldThenDamp keeps holding the position stop_hold_s longer first (docs/operations.md).
enum class StopMode : uint8_t { kDamp, kHoldThenDamp };

struct ExecutorConfig {
  Interpolation interpolation = Interpolation::kLinear;
  UnderrunPolicy underrun = UnderrunPolicy::kDecelerate;
  double decelerate_time_s = 0.2;  // ramp velocity to zero within this time
  double damp_kd = 1.0;            // damping gain for damp policies
  uint32_t overrun_limit = 10;     // consecutive missed deadlines that latch a fault
  LateChunkPolicy late_chunk = LateChunkPolicy::kAccept;
  SafeState fault_state = SafeState::kHold;
  StopMode stop_mode = StopMode::kDamp;
  double stop_hold_s = 2.0;         // kHoldThenDamp: how long the stopped robot is held
  double max_tracking_error = 0.0;  // rad; |q - q_cmd| beyond this latches a fault; 0 = off
  // A chunk with a row outside [position_min - m, position_max + m] of a joint is rejected whole
  // (out_of_limits); the safety filter only smooths what passes.
  double reject_margin = 0.05;
  // ... and one whose consecutive rows move a joint faster than this x velocity_max (a jump no
  // policy means; moderate overspeed is the safety filter's to smooth).
  double reject_velocity_factor = 10.0;
};

struct SimConfig {
  uint64_t seed = 1;
  std::vector<double> initial_position;  // per joint; empty = mid of limits
  double inertia = 0.05;                 // kg m^2 per joint (reflected)
  double damping = 0.05;                 // viscous friction, Nm s/rad
  double coulomb_friction = 0.0;         // Nm
  double position_noise = 0.0;           // std dev of measured position, rad
  double velocity_noise = 0.0;           // std dev of measured velocity, rad/s
  uint32_t command_latency_ticks = 0;    // commands take effect this many ticks later
  uint32_t substeps = 4;                 // integration substeps per tick
};

struct HalConfig {
  std::string type = "sim";  // sim | can | dds | mujoco
  SimConfig sim;
  std::optional<MujocoHalConfig> mujoco;
  // Parsed whenever present, whatever hal.type selects (drift-canmotors and drift-ddspeer read
  // the robot side from the same file).
  std::optional<CanHalConfig> can;
  std::optional<DdsHalConfig> dds;
};

struct TrajectorySourceConfig {
  std::string file;  // CSV or YAML waypoints, relative to the config file
  bool loop = true;
  double approach_time_s = 1.0;  // minimum-jerk move from the measured state to waypoint 0
  uint32_t republish_rows = 0;   // publish the next chunk when this many rows remain; 0 = H/2
};

struct PolicyConfig {
  std::string source = "trajectory";  // trajectory | builtin | external | mujoco_expert
  TrajectorySourceConfig trajectory;
  MujocoExpertConfig mujoco_expert;
  std::optional<WorkerConfig> builtin;
  std::optional<ExternalSourceConfig> external;
  FeatureSourceConfig features;  // policy.features: sim (the default) | builtin | shm | dds
};

struct TelemetryConfig {
  double status_period_s = 1.0;           // terminal status line period
  uint32_t delay_log = 256;               // adoption events kept in shm
  std::optional<DdsTelemetryConfig> dds;  // telemetry.dds: DDS telemetry for every HAL
};

enum class LogLevelSetting : uint8_t { kDebug, kInfo, kWarning, kError };

struct LoggingConfig {
  LogLevelSetting level = LogLevelSetting::kInfo;  // lowest level written (SIGHUP-reloadable)
};

// recording: MCAP files of what the executor did (docs/recording.md). Restart-only keys.
struct RecordingConfig {
  bool enabled = false;                    // false: no recorder, `driftctl record` refused
  std::string dir = "recordings";          // relative to the config file
  bool autostart = false;                  // the first episode starts at activation
  uint64_t max_file_bytes = 256ULL << 20;  // an episode file stops growing here
  uint64_t max_dir_bytes = 2ULL << 30;     // *.mcap in dir; a new episode is refused above it
  std::string compression = "zstd";        // zstd | none (MCAP chunk compression)
  uint64_t chunk_bytes = 1ULL << 20;       // uncompressed bytes per MCAP chunk
  uint32_t ring_ticks = 1024;              // RT -> writer ring (tick records)
  uint32_t ring_chunks = 64;               // RT -> writer ring (chunk captures)
  // recording.cameras: the observation board's frames as JPEG (docs/recording.md).
  bool cameras_enabled = true;   // record them when the run has an observation board
  int jpeg_quality = 90;         // 1..100 (OpenCV IMWRITE_JPEG_QUALITY)
  double cameras_max_fps = 0.0;  // per camera; 0 = every frame the board shows
};

struct Config {
  std::string file;  // absolute path of the loaded file
  RobotConfig robot;
  RatesConfig rates;
  RtConfig rt;
  QueueConfig queue;
  ExecutorConfig executor;
  HalConfig hal;
  PolicyConfig policy;
  std::vector<CameraConfig> cameras;  // docs/cameras.md; empty if absent
  TelemetryConfig telemetry;
  LoggingConfig logging;
  RecordingConfig recording;

  // Every leaf key path of the file and its text ("cameras[0].fps" -> "30"): what the SIGHUP
  // reload compares, so that no key can change unnoticed (daemon/config_reload.cpp).
  std::map<std::string, std::string> key_values;

  // Paths in the file are relative to the file's folder.
  std::string resolvePath(const std::string& p) const;
};

struct LoadOptions {
  // Replaces queue.shm_name before the sections that derive names from it (the vision boards)
  // are parsed (driftd --shm-name).
  std::string shm_name;
  // Sets rates.sim_speed (driftd --sim-speed); != 1 needs hal.type sim or mujoco.
  double sim_speed = 1.0;
};

// The one entry point: reads the file (a regular file of at most kMaxConfigBytes, see
// config/yaml_load.hpp), parses exactly one YAML document without duplicate keys into every
// typed section and runs every check that needs only the file and this machine (CPU ids, CAN
// motor ranges and bus capacity, ...). Errors read "file:line:col: key.path: cause".
Result<Config> loadConfig(const std::string& path, const LoadOptions& opts = {});
Result<Config> parseConfig(const std::string& yaml_text, const std::string& name,
                           const LoadOptions& opts = {});

const char* toString(Interpolation v);
const char* toString(UnderrunPolicy v);
const char* toString(LateChunkPolicy v);
const char* toString(SafeState v);
const char* toString(StopMode v);
const char* toString(LogLevelSetting v);

}  // namespace drift::config
