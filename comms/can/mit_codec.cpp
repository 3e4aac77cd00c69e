#include "comms/can/mit_codec.hpp"

#include <algorithm>
#include <cmath>

namespace drift::comms::can::mit {

uint32_t toUint(double x, double min, double max, int bits) noexcept {
  const double top = static_cast<double>((1U << bits) - 1U);
  if (!(max > min)) return 0;
  // Saturate in floating point first: the cast below is only defined for in-range values.
  const double clamped = std::clamp(std::isnan(x) ? min : x, min, max);
  const double scaled = (clamped - min) * top / (max - min);
  // Half away from zero, independent of the FP rounding mode.
  return static_cast<uint32_t>(std::clamp(std::round(scaled), 0.0, top));
}

double fromUint(uint32_t u, double min, double max, int bits) noexcept {
  const double top = static_cast<double>((1U << bits) - 1U);
  return min + static_cast<double>(u) * (max - min) / top;
}

int saturatedFields(const Command& c, const Range& r) noexcept {
  auto out = [](double x, double lo, double hi) { return (x < lo || x > hi) ? 1 : 0; };
  return out(c.p, r.p_min, r.p_max) + out(c.v, r.v_min, r.v_max) + out(c.kp, r.kp_min, r.kp_max) +
         out(c.kd, r.kd_min, r.kd_max) + out(c.t, r.t_min, r.t_max);
}

bool packCommand(uint32_t motor_id, const Command& c, const Range& r, Frame& out) noexcept {
  if (!std::isfinite(c.p) || !std::isfinite(c.v) || !std::isfinite(c.kp) || !std::isfinite(c.kd) ||
      !std::isfinite(c.t)) {
    return false;
  }
  const uint32_t p = toUint(c.p, r.p_min, r.p_max, 16);
  const uint32_t v = toUint(c.v, r.v_min, r.v_max, 12);
  const uint32_t kp = toUint(c.kp, r.kp_min, r.kp_max, 12);
  const uint32_t kd = toUint(c.kd, r.kd_min, r.kd_max, 12);
  uint32_t t = toUint(c.t, r.t_min, r.t_max, 12);
  // All-ones p/v/kp/kd with t in FFB..FFE would read as a special frame on the motor.
  if (p == 0xFFFF && v == 0xFFF && kp == 0xFFF && kd == 0xFFF && t >= 0xFFB && t <= 0xFFE) {
    t = 0xFFA;
  }
  Frame f;
  f.id = motor_id & CAN_SFF_MASK;
  f.len = 8;
  f.data[0] = static_cast<uint8_t>(p >> 8);
  f.data[1] = static_cast<uint8_t>(p & 0xFF);
  f.data[2] = static_cast<uint8_t>(v >> 4);
  f.data[3] = static_cast<uint8_t>(((v & 0xF) << 4) | (kp >> 8));
  f.data[4] = static_cast<uint8_t>(kp & 0xFF);
  f.data[5] = static_cast<uint8_t>(kd >> 4);
  f.data[6] = static_cast<uint8_t>(((kd & 0xF) << 4) | (t >> 8));
  f.data[7] = static_cast<uint8_t>(t & 0xFF);
  out = f;
  return true;
}

std::optional<Command> unpackCommand(const Frame& f, const Range& r) noexcept {
  if (f.len != 8 || f.isError() || f.isRemote() || f.fd || asSpecial(f)) return std::nullopt;
  const uint8_t* d = f.data.data();
  const uint32_t p = (uint32_t{d[0]} << 8) | d[1];
  const uint32_t v = (uint32_t{d[2]} << 4) | (d[3] >> 4);
  const uint32_t kp = ((uint32_t{d[3]} & 0xF) << 8) | d[4];
  const uint32_t kd = (uint32_t{d[5]} << 4) | (d[6] >> 4);
  const uint32_t t = ((uint32_t{d[6]} & 0xF) << 8) | d[7];
  Command c;
  c.p = fromUint(p, r.p_min, r.p_max, 16);
  c.v = fromUint(v, r.v_min, r.v_max, 12);
  c.kp = fromUint(kp, r.kp_min, r.kp_max, 12);
  c.kd = fromUint(kd, r.kd_min, r.kd_max, 12);
  c.t = fromUint(t, r.t_min, r.t_max, 12);
  return c;
}

Frame specialFrame(uint32_t motor_id, Special s) noexcept {
  Frame f;
  f.id = motor_id & CAN_SFF_MASK;
  f.len = 8;
  for (int i = 0; i < 7; ++i)
    f.data[static_cast<size_t>(i)] = 0xFF;
  f.data[7] = static_cast<uint8_t>(s);
  return f;
}

std::optional<Special> asSpecial(const Frame& f) noexcept {
  if (f.len != 8 || f.isError() || f.isRemote()) return std::nullopt;
  for (int i = 0; i < 7; ++i) {
    if (f.data[static_cast<size_t>(i)] != 0xFF) return std::nullopt;
  }
  switch (f.data[7]) {
    case 0xFB:
      return Special::kClearError;
    case 0xFC:
      return Special::kEnter;
    case 0xFD:
      return Special::kExit;
    case 0xFE:
      return Special::kZero;
    default:
      return std::nullopt;
  }
}

uint8_t expectedReplyLength(ReplyFormat fmt) noexcept {
  return fmt == ReplyFormat::kCheetah6 ? 6 : 8;
}

bool packReply(uint32_t reply_can_id, const Reply& rep, const Range& r, Frame& out) noexcept {
  if (!std::isfinite(rep.p) || !std::isfinite(rep.v) || !std::isfinite(rep.t)) return false;
  const uint32_t p = toUint(rep.p, r.p_min, r.p_max, 16);
  const uint32_t v = toUint(rep.v, r.v_min, r.v_max, 12);
  const uint32_t t = toUint(rep.t, r.t_min, r.t_max, 12);
  Frame f;
  f.id = reply_can_id & CAN_SFF_MASK;
  f.len = expectedReplyLength(r.reply);
  f.data[0] = r.reply == ReplyFormat::kDamiao8
                  ? static_cast<uint8_t>((rep.id & 0x0F) | ((rep.error & 0x0F) << 4))
                  : rep.id;
  f.data[1] = static_cast<uint8_t>(p >> 8);
  f.data[2] = static_cast<uint8_t>(p & 0xFF);
  f.data[3] = static_cast<uint8_t>(v >> 4);
  f.data[4] = static_cast<uint8_t>(((v & 0xF) << 4) | (t >> 8));
  f.data[5] = static_cast<uint8_t>(t & 0xFF);
  if (r.reply == ReplyFormat::kCubeMars8) {
    f.data[6] =
        static_cast<uint8_t>(static_cast<int8_t>(std::clamp<int>(rep.temperature, -128, 127)));
    f.data[7] = rep.error;
  } else if (r.reply == ReplyFormat::kDamiao8) {
    f.data[6] = static_cast<uint8_t>(std::clamp<int>(rep.temperature, 0, 255));
    f.data[7] = static_cast<uint8_t>(std::clamp<int>(rep.temperature2, 0, 255));
  }
  out = f;
  return true;
}

std::optional<uint8_t> replyMotorId(const Frame& f, ReplyFormat fmt) noexcept {
  if (f.len < 1) return std::nullopt;
  return fmt == ReplyFormat::kDamiao8 ? static_cast<uint8_t>(f.data[0] & 0x0F) : f.data[0];
}

std::optional<Reply> parseReply(const Frame& f, const Range& r) noexcept {
  if (f.isError() || f.isRemote() || f.fd || f.len != expectedReplyLength(r.reply)) {
    return std::nullopt;
  }
  const uint8_t* d = f.data.data();
  Reply rep;
  const uint32_t p = (uint32_t{d[1]} << 8) | d[2];
  const uint32_t v = (uint32_t{d[3]} << 4) | (d[4] >> 4);
  const uint32_t t = ((uint32_t{d[4]} & 0xF) << 8) | d[5];
  rep.p = fromUint(p, r.p_min, r.p_max, 16);
  rep.v = fromUint(v, r.v_min, r.v_max, 12);
  rep.t = fromUint(t, r.t_min, r.t_max, 12);
  switch (r.reply) {
    case ReplyFormat::kCheetah6:
      rep.id = d[0];
      break;
    case ReplyFormat::kCubeMars8:
      rep.id = d[0];
      rep.temperature = static_cast<int8_t>(d[6]);
      rep.error = d[7];
      break;
    case ReplyFormat::kDamiao8:
      rep.id = d[0] & 0x0F;
      rep.error = static_cast<uint8_t>(d[0] >> 4);
      rep.temperature = d[6];
      rep.temperature2 = d[7];
      break;
  }
  return rep;
}

const char* errorText(ReplyFormat fmt, uint8_t code) noexcept {
  if (fmt == ReplyFormat::kDamiao8) {
    switch (code) {
      case 0x0:
        return "";  // disabled
      case 0x1:
        return "";  // enabled
      case 0x8:
        return "overvoltage";
      case 0x9:
        return "undervoltage";
      case 0xA:
        return "overcurrent";
      case 0xB:
        return "MOS overtemperature";
      case 0xC:
        return "coil overtemperature";
      case 0xD:
        return "communication lost (motor watchdog)";
      case 0xE:
        return "overload";
      default:
        return "unknown error";
    }
  }
  if (fmt == ReplyFormat::kCubeMars8) {
    switch (code) {
      case 0:
        return "";
      case 1:
        return "motor overtemperature";
      case 2:
        return "overcurrent";
      case 3:
        return "overvoltage";
      case 4:
        return "undervoltage";
      case 5:
        return "encoder fault";
      case 6:
        return "MOS overtemperature";
      case 7:
        return "motor locked";
      default:
        return "unknown error";
    }
  }
  return "";
}

bool isFaultCode(ReplyFormat fmt, uint8_t code) noexcept {
  if (fmt == ReplyFormat::kDamiao8) return code >= 0x8;
  if (fmt == ReplyFormat::kCubeMars8) return code != 0;
  return false;
}

}  // namespace drift::comms::can::mit
