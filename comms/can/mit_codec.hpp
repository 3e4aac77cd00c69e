#pragma once
// MIT mini-cheetah motor protocol (T-Motor AK series, CubeMars, Damiao in MIT mode).
//
// Command (host -> motor, standard id = motor id, 8 bytes), big-endian bit fields:
//   p:16 | v:12 | kp:12 | kd:12 | t:12
//   b0 = p[15:8]  b1 = p[7:0]  b2 = v[11:4]  b3 = v[3:0]<<4 | kp[11:8]  b4 = kp[7:0]
//   b5 = kd[11:4] b6 = kd[3:0]<<4 | t[11:8]  b7 = t[7:0]
// Each field maps [min, max] linearly onto [0, 2^bits - 1]; the host saturates every value to
// its range before the conversion (an out-of-range or huge float must never wrap), rounds to
// the nearest count, and refuses non-finite values outright.
// Special frames: FF FF FF FF FF FF FF FC enter motor mode, ...FD exit (limp), ...FE set the
// current position as zero, ...FB clear error (Damiao). A command whose bytes would equal a
// special frame (every field at its maximum) is moved one torque count down so that it can
// never be mistaken for one.
// Reply (motor -> host), three layouts selected by the motor model:
//   cheetah6  : b0 id | p:16 | v:12 | t:12                       (6 bytes, mini-cheetah/AK)
//   cubemars8 : cheetah6 + b6 temperature (int8, degC) + b7 error code   (8 bytes)
//   damiao8   : b0 = id[3:0] | error[7:4] | p | v | t | b6 MOS temp | b7 rotor temp (8 bytes)
// Every function here is pure and RT-safe.

#include <cstdint>
#include <optional>

#include "comms/can/frame.hpp"
#include "config/hal_can.hpp"

namespace drift::comms::can::mit {

// The reply layouts and a model's ranges are configuration (hal.can.models), so their types live
// in config/hal_can.hpp; the codec uses them under its own names.
using ReplyFormat = config::MitReplyFormat;
using Range = config::MitRange;

struct Command {
  double p = 0.0, v = 0.0, kp = 0.0, kd = 0.0, t = 0.0;
};

struct Reply {
  uint8_t id = 0;  // motor id from the payload
  double p = 0.0, v = 0.0, t = 0.0;
  int16_t temperature = 0;   // degC (MOS temperature for Damiao); 0 when the format has none
  int16_t temperature2 = 0;  // Damiao rotor temperature
  uint8_t error = 0;         // vendor error code (0 = none; see docs/can.md)
};

enum class Special : uint8_t { kEnter = 0xFC, kExit = 0xFD, kZero = 0xFE, kClearError = 0xFB };

// Field conversions (exposed for tests): saturating, round-to-nearest.
uint32_t toUint(double x, double min, double max, int bits) noexcept;
double fromUint(uint32_t u, double min, double max, int bits) noexcept;

// Counts a command would saturate (how many of the five fields were outside their range).
int saturatedFields(const Command& c, const Range& r) noexcept;

// Packs a command frame for `motor_id`; false (frame untouched) if any value is non-finite.
bool packCommand(uint32_t motor_id, const Command& c, const Range& r, Frame& out) noexcept;
// Inverse of packCommand (used by the simulated motors and the frame-log checks).
std::optional<Command> unpackCommand(const Frame& f, const Range& r) noexcept;

Frame specialFrame(uint32_t motor_id, Special s) noexcept;
// The special frame `f` is, if any (8 bytes, seven FF then FB..FE).
std::optional<Special> asSpecial(const Frame& f) noexcept;

// Reply codec. parseReply() fails (nullopt) on a payload length that does not fit the format.
bool packReply(uint32_t reply_can_id, const Reply& rep, const Range& r, Frame& out) noexcept;
std::optional<Reply> parseReply(const Frame& f, const Range& r) noexcept;
// Motor id carried by a reply payload (Damiao: low nibble only); nullopt if the frame is empty.
std::optional<uint8_t> replyMotorId(const Frame& f, ReplyFormat fmt) noexcept;
uint8_t expectedReplyLength(ReplyFormat fmt) noexcept;

// Text for a vendor error code ("overcurrent", ...); "" for "no error" codes.
const char* errorText(ReplyFormat fmt, uint8_t code) noexcept;
// True when `code` means the motor stopped driving (a fault for the HAL).
bool isFaultCode(ReplyFormat fmt, uint8_t code) noexcept;

}  // namespace drift::comms::can::mit
