#include "record/record_schema.hpp"

#include <nlohmann/json.hpp>

#include "record/recorder.hpp"
#include "rt/shm_layout.hpp"

namespace drift::record {

using nlohmann::json;

namespace {

template <typename T>
json arr(const T& a, uint32_t n) {
  json j = json::array();
  for (uint32_t i = 0; i < n; ++i)
    j.push_back(a[i]);
  return j;
}

const char* pollName(uint8_t e) {
  switch (static_cast<rt::PollResult::Event>(e)) {
    case rt::PollResult::Event::kAdopted:
      return "adopted";
    case rt::PollResult::Event::kRejected:
      return "rejected";
    case rt::PollResult::Event::kPending:
      return "pending";
    default:
      return "none";
  }
}

// A short JSON Schema per topic: enough for Foxglove and other readers to type the fields.
std::string schemaFor(const std::string& title, const json& props) {
  return json{{"$schema", "https://json-schema.org/draft/2020-12/schema"},
              {"title", title},
              {"type", "object"},
              {"properties", props}}
      .dump();
}

json num() {
  return {{"type", "number"}};
}
json integer() {
  return {{"type", "integer"}};
}
json str() {
  return {{"type", "string"}};
}
json boolean() {
  return {{"type", "boolean"}};
}
json numbers() {
  return {{"type", "array"}, {"items", {{"type", {"number", "null"}}}}};
}

}  // namespace

const char* toString(hal::CommandMode m) {
  switch (m) {
    case hal::CommandMode::kPosition:
      return "position";
    case hal::CommandMode::kDamp:
      return "damp";
    case hal::CommandMode::kDisabled:
      return "disabled";
  }
  return "?";
}

Result<Channels> addChannels(McapWriter& w) {
  const json state = {{"type", "object"},
                      {"properties",
                       {{"stamp_ns", integer()},
                        {"position", numbers()},
                        {"velocity", numbers()},
                        {"effort", numbers()}}}};
  const json command = {{"type", "object"},
                        {"properties",
                         {{"mode", str()},
                          {"position", numbers()},
                          {"velocity", numbers()},
                          {"effort", numbers()},
                          {"kp", numbers()},
                          {"kd", numbers()}}}};
  struct Def {
    const char* topic;
    const char* schema;
    json props;
    uint16_t Channels::*field;
  };
  const Def defs[] = {
      {kTopicActivation,
       "drift.Activation",
       {{"format", integer()},
        {"config_path", str()},
        {"from_activation", boolean()},
        {"joints", integer()},
        {"motor_hz", num()},
        {"ticks_per_step", integer()},
        {"epoch", integer()},
        {"state", state},
        {"command", command},
        {"why", str()}},
       &Channels::activation},
      {kTopicTick,
       "drift.Tick",
       {{"tick", integer()},       {"k", integer()},
        {"wake_ns", integer()},    {"deadline_ns", integer()},
        {"read", str()},           {"write", str()},
        {"lifecycle", str()},      {"fault", str()},
        {"epoch", integer()},      {"seq", integer()},
        {"prefix_len", integer()}, {"exec_offset", integer()},
        {"clamps", integer()},     {"clamp_limits", integer()},
        {"poll", str()},           {"took_estop", boolean()},
        {"took_reset", boolean()}, {"safe_stop", boolean()},
        {"state", state},          {"command", command}},
       &Channels::tick},
      {kTopicTiming,
       "drift.Timing",
       {{"tick", integer()}, {"missed", integer()}},
       &Channels::timing},
      {kTopicChunk,
       "drift.Chunk",
       {{"tick", integer()},
        {"k", integer()},
        {"seq", integer()},
        {"epoch", integer()},
        {"exec_epoch", integer()},
        {"start_step", integer()},
        {"obs_step", integer()},
        {"rows", integer()},
        {"dims", integer()},
        {"prefix_len", integer()},
        {"exec_offset", integer()},
        {"created_ns", integer()},
        {"source", integer()},
        {"captured", boolean()},
        {"held_at_start", boolean()},
        {"candidate_at_start", boolean()},
        {"mask", {{"type", "array"}, {"items", integer()}}},
        {"data", {{"type", "array"}, {"items", numbers()}}}},
       &Channels::chunk},
      {kTopicChunkEvent,
       "drift.ChunkEvent",
       {{"tick", integer()},
        {"k", integer()},
        {"event", str()},
        {"seq", integer()},
        {"reason", str()},
        {"late", boolean()},
        {"delay", integer()},
        {"prefix_len", integer()},
        {"exec_offset", integer()},
        {"epoch", integer()},
        {"superseded_seq", integer()},
        {"seam_pos", num()},
        {"seam_slope", num()}},
       &Channels::chunk_event},
      {kTopicEvent,
       "drift.Event",
       {{"tick", integer()},
        {"k", integer()},
        {"kind", str()},
        {"from", str()},
        {"to", str()},
        {"fault", str()},
        {"what", str()}},
       &Channels::event},
      {kTopicSnapshot,
       "drift.Snapshot",
       {{"tick", integer()},
        {"k", integer()},
        {"epoch", integer()},
        {"mode", integer()},
        {"lifecycle", str()},
        {"fault", str()},
        {"decel_t", num()},
        {"decel_v0", numbers()},
        {"filter_pos", numbers()},
        {"filter_vel", numbers()},
        {"consecutive_missed", integer()},
        {"consecutive_write_errors", integer()},
        {"hal_was_stale", boolean()},
        {"hal_damp", boolean()},
        {"safe_stopped", boolean()},
        {"rejections", integer()},
        {"rejections_logged", integer()},
        {"state", state},
        {"command", command},
        {"reader", {{"type", "object"}}}},
       &Channels::snapshot},
      {kTopicProvenance,
       "drift.Provenance",
       {{"seq", integer()},
        {"k0", integer()},
        {"obs_step", integer()},
        {"feature_seq", integer()},
        {"obs_frame_seq0", integer()},
        {"obs_capture_ns", integer()},
        {"obs_state_ns", integer()},
        {"request_ns", integer()},
        {"publish_ns", integer()}},
       &Channels::provenance},
  };
  Channels ch;
  for (const Def& d : defs) {
    auto s = w.addSchema(d.schema, "jsonschema", schemaFor(d.schema, d.props));
    if (!s) return makeError(s.error());
    auto c = w.addChannel(s.value(), d.topic, "json");
    if (!c) return makeError(c.error());
    ch.*(d.field) = c.value();
  }
  return ch;
}

std::string activationJson(const std::string& config_path, bool from_activation,
                           const std::optional<hal::RobotState>& state, const hal::Command& hold,
                           uint64_t epoch, uint32_t joints, double motor_hz,
                           uint32_t ticks_per_step, const std::string& why) {
  json j = {{"format", kRecordingFormat},
            {"config_path", config_path},
            {"from_activation", from_activation},
            {"joints", joints},
            {"motor_hz", motor_hz},
            {"ticks_per_step", ticks_per_step},
            {"epoch", epoch},
            {"why", why}};
  if (state) {
    j["state"] = {{"stamp_ns", state->stamp_ns},
                  {"position", arr(state->position, joints)},
                  {"velocity", arr(state->velocity, joints)},
                  {"effort", arr(state->effort, joints)}};
    j["command"] = {{"mode", toString(hold.mode)},
                    {"position", arr(hold.position, joints)},
                    {"velocity", arr(hold.velocity, joints)},
                    {"effort", arr(hold.effort, joints)},
                    {"kp", arr(hold.kp, joints)},
                    {"kd", arr(hold.kd, joints)}};
  }
  return j.dump();
}

std::string tickJson(const TickRecord& t) {
  const uint32_t n = t.joints;
  json j = {{"tick", t.tick},
            {"k", t.k},
            {"wake_ns", t.wake_ns},
            {"deadline_ns", t.deadline_ns},
            {"read", hal::toString(static_cast<hal::HalStatus>(t.read_status))},
            {"write", hal::toString(static_cast<hal::HalStatus>(t.write_status))},
            {"lifecycle", rt::toString(static_cast<rt::Lifecycle>(t.lifecycle))},
            {"fault", rt::toString(static_cast<rt::FaultCode>(t.fault))},
            {"epoch", t.epoch},
            {"seq", t.current_seq},
            {"prefix_len", t.prefix_len},
            {"exec_offset", t.exec_offset},
            {"clamps", t.clamps},
            {"clamp_limits", t.clamp_limits},
            {"poll", pollName(t.poll_event)},
            {"took_estop", t.took_estop != 0},
            {"took_reset", t.took_reset != 0},
            {"safe_stop", t.saw_safe_stop != 0},
            {"state",
             {{"stamp_ns", t.stamp_ns},
              {"position", arr(t.position, n)},
              {"velocity", arr(t.velocity, n)},
              {"effort", arr(t.effort, n)}}},
            {"command",
             {{"mode", toString(static_cast<hal::CommandMode>(t.cmd_mode))},
              {"position", arr(t.cmd_position, n)},
              {"velocity", arr(t.cmd_velocity, n)},
              {"effort", arr(t.cmd_effort, n)},
              {"kp", arr(t.kp, n)},
              {"kd", arr(t.kd, n)}}}};
  return j.dump();
}

std::string timingJson(const TickRecord& t) {
  return json{{"tick", t.tick}, {"missed", t.missed}}.dump();
}

std::string chunkJson(const ChunkCapture& c) {
  json rows = json::array();
  if (c.captured != 0) {
    for (uint32_t r = 0; r < c.rows; ++r) {
      json row = json::array();
      for (uint32_t d = 0; d < c.dims; ++d)
        row.push_back(c.data[static_cast<size_t>(r) * c.dims + d]);
      rows.push_back(std::move(row));
    }
  }
  return json{{"tick", c.tick},
              {"k", c.k},
              {"seq", c.seq},
              {"epoch", c.epoch},
              {"exec_epoch", c.exec_epoch},
              {"start_step", c.start_step},
              {"obs_step", c.obs_step},
              {"rows", c.rows},
              {"dims", c.dims},
              {"prefix_len", c.prefix_len},
              {"exec_offset", c.exec_offset},
              {"created_ns", c.created_ns},
              {"source", c.source},
              {"captured", c.captured != 0},
              {"held_at_start", c.held_at_start != 0},
              {"candidate_at_start", c.candidate_at_start != 0},
              {"mask", c.captured != 0 ? arr(c.mask, c.dims) : json::array()},
              {"data", rows}}
      .dump();
}

std::string chunkEventJson(const TickRecord& t) {
  json j = {{"tick", t.tick},
            {"k", t.k},
            {"event", t.poll_event == 0 ? "superseded" : pollName(t.poll_event)},
            {"seq", t.poll_event == 0 ? t.superseded_seq : t.poll_seq},
            {"reason", rt::toString(static_cast<rt::RejectReason>(t.poll_reason))},
            {"late", t.late != 0},
            {"delay", t.delay},
            {"prefix_len", t.prefix_len},
            {"exec_offset", t.exec_offset},
            {"epoch", t.epoch},
            {"superseded_seq", t.superseded_seq}};
  if (t.has_seam != 0) {
    j["seam_pos"] = t.seam_pos;
    j["seam_slope"] = t.seam_slope;
  }
  return j.dump();
}

std::string lifecycleJson(const TickRecord& t, uint8_t prev_lifecycle, uint8_t prev_fault) {
  const bool lc = t.lifecycle != prev_lifecycle;
  return json{{"tick", t.tick},
              {"k", t.k},
              {"kind", lc ? "lifecycle" : "fault"},
              {"from", lc ? rt::toString(static_cast<rt::Lifecycle>(prev_lifecycle))
                          : rt::toString(static_cast<rt::FaultCode>(prev_fault))},
              {"to", lc ? rt::toString(static_cast<rt::Lifecycle>(t.lifecycle))
                        : rt::toString(static_cast<rt::FaultCode>(t.fault))},
              {"fault", rt::toString(static_cast<rt::FaultCode>(t.fault))}}
      .dump();
}

std::string snapshotJson(const SnapshotRecord& r) {
  const rt::ExecutorSnapshot& s = r.s;
  const uint32_t n = r.joints;
  const rt::ReaderSnapshot& rd = s.reader;
  return json{{"tick", s.tick},
              {"k", r.k},
              {"epoch", s.epoch},
              {"mode", s.mode},
              {"lifecycle", rt::toString(static_cast<rt::Lifecycle>(s.lifecycle))},
              {"fault", rt::toString(static_cast<rt::FaultCode>(s.fault))},
              {"decel_t", s.decel_t},
              {"decel_v0", arr(s.decel_v0, n)},
              {"filter_pos", arr(s.filter_pos, n)},
              {"filter_vel", arr(s.filter_vel, n)},
              {"consecutive_missed", s.consecutive_missed},
              {"consecutive_write_errors", s.consecutive_write_errors},
              {"hal_was_stale", s.hal_was_stale},
              {"hal_damp", s.hal_damp},
              {"safe_stopped", s.safe_stopped},
              {"rejections", s.rejections},
              {"rejections_logged", s.rejections_logged},
              {"state",
               {{"stamp_ns", s.state.stamp_ns},
                {"position", arr(s.state.position, n)},
                {"velocity", arr(s.state.velocity, n)},
                {"effort", arr(s.state.effort, n)}}},
              {"command",
               {{"mode", toString(s.cmd.mode)},
                {"position", arr(s.cmd.position, n)},
                {"velocity", arr(s.cmd.velocity, n)},
                {"effort", arr(s.cmd.effort, n)},
                {"kp", arr(s.cmd.kp, n)},
                {"kd", arr(s.cmd.kd, n)}}},
              {"reader",
               {{"held_seq", rd.held_seq},
                {"candidate_seq", rd.candidate_seq},
                {"pending", rd.pending},
                {"validated_rows", rd.validated_rows},
                {"bad_bits", rd.bad_bits},
                {"rows_per_tick", rd.rows_per_tick},
                {"arrival_k", rd.arrival_k},
                {"late_reported_seq", rd.late_reported_seq},
                {"seen_latest_seq", rd.seen_latest >> 8}}}}
      .dump();
}

std::string provenanceJson(const ChunkProvenance& p) {
  return json{{"seq", p.chunk_seq},
              {"k0", p.k0},
              {"obs_step", p.obs_step},
              {"feature_seq", p.feature_seq},
              {"obs_frame_seq0", p.obs_frame_seq0},
              {"obs_capture_ns", p.obs_capture_ns},
              {"obs_state_ns", p.obs_state_ns},
              {"request_ns", p.request_ns},
              {"publish_ns", p.publish_ns}}
      .dump();
}

std::string eventJson(const std::string& kind, uint64_t tick, int64_t k, const std::string& what) {
  return json{{"tick", tick}, {"k", k}, {"kind", kind}, {"what", what}}.dump();
}

}  // namespace drift::record
