#include "drivers/can/e2e.hpp"

namespace flexarm::can {
namespace {

struct Crc8Table {
  std::uint8_t t[256] = {};
  constexpr Crc8Table() {
    for (int b = 0; b < 256; ++b) {
      unsigned c = static_cast<unsigned>(b);
      for (int i = 0; i < 8; ++i) c = (c & 0x80u) != 0 ? ((c << 1) ^ 0x1Du) & 0xFFu : (c << 1) & 0xFFu;
      t[b] = static_cast<std::uint8_t>(c);
    }
  }
};
constexpr Crc8Table kCrc8{};

inline std::uint8_t crc8_update(std::uint8_t reg, std::uint8_t byte) {
  return kCrc8.t[static_cast<std::uint8_t>(reg ^ byte)];
}

}  // namespace

std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t len) {
  std::uint8_t reg = 0xFF;
  for (std::size_t i = 0; i < len; ++i) reg = crc8_update(reg, data[i]);
  return static_cast<std::uint8_t>(reg ^ 0xFFu);
}

std::uint8_t e2e_crc(std::uint16_t data_id, const std::uint8_t* frame, std::size_t len) {
  std::uint8_t reg = 0xFF;
  reg = crc8_update(reg, static_cast<std::uint8_t>(data_id & 0xFFu));
  reg = crc8_update(reg, static_cast<std::uint8_t>(data_id >> 8));
  for (std::size_t i = 1; i < len; ++i) reg = crc8_update(reg, frame[i]);
  return static_cast<std::uint8_t>(reg ^ 0xFFu);
}

void e2e_protect(std::uint16_t data_id, std::uint8_t counter, std::uint8_t* frame, std::size_t len) {
  frame[1] = static_cast<std::uint8_t>((frame[1] & 0xF0u) | (counter & 0x0Fu));
  frame[0] = e2e_crc(data_id, frame, len);
}

std::uint8_t E2eSender::protect(std::uint8_t* frame, std::size_t len) {
  const std::uint8_t used = counter_;
  e2e_protect(data_id_, used, frame, len);
  counter_ = static_cast<std::uint8_t>((counter_ + 1u) & 0x0Fu);
  return used;
}

const char* to_string(E2eVerdict v) {
  switch (v) {
    case E2eVerdict::kOk: return "ok";
    case E2eVerdict::kWrongCrc: return "wrong_crc";
    case E2eVerdict::kRepeated: return "repeated";
    case E2eVerdict::kSkipped: return "skipped";
    case E2eVerdict::kWrongLength: return "wrong_length";
    case E2eVerdict::kStale: return "stale";
  }
  return "?";
}

std::uint64_t E2eCounters::rejected() const {
  return count(E2eVerdict::kWrongCrc) + count(E2eVerdict::kRepeated) + count(E2eVerdict::kSkipped) +
         count(E2eVerdict::kWrongLength);
}

void E2eReceiver::configure(const E2eConfig& cfg) {
  cfg_ = cfg;
  reset();
}

void E2eReceiver::reset() {
  has_counter_ = false;
  has_ok_ = false;
  last_counter_ = 0;
  last_ok_tick_ = 0;
}

E2eVerdict E2eReceiver::check(const std::uint8_t* frame, std::size_t len, std::int64_t tick) {
  if (len != cfg_.length || len < 2) return count(E2eVerdict::kWrongLength);
  if (e2e_crc(cfg_.data_id, frame, len) != frame[0]) return count(E2eVerdict::kWrongCrc);
  const std::uint8_t c = e2e_counter_of(frame);
  if (has_counter_) {
    const unsigned delta = (static_cast<unsigned>(c) - last_counter_) & 0x0Fu;
    if (delta == 0) return count(E2eVerdict::kRepeated);
    if (delta > cfg_.max_delta_counter) {
      last_counter_ = c;  // re-synchronize: the next frame in sequence is accepted
      has_counter_ = true;
      return count(E2eVerdict::kSkipped);
    }
  }
  has_counter_ = true;
  last_counter_ = c;
  last_ok_tick_ = tick;
  has_ok_ = true;
  return count(E2eVerdict::kOk);
}

E2eVerdict E2eReceiver::peek(const std::uint8_t* frame, std::size_t len) const {
  if (len != cfg_.length || len < 2) return E2eVerdict::kWrongLength;
  if (e2e_crc(cfg_.data_id, frame, len) != frame[0]) return E2eVerdict::kWrongCrc;
  if (!has_counter_) return E2eVerdict::kOk;
  const unsigned delta = (static_cast<unsigned>(e2e_counter_of(frame)) - last_counter_) & 0x0Fu;
  if (delta == 0) return E2eVerdict::kRepeated;
  return delta > cfg_.max_delta_counter ? E2eVerdict::kSkipped : E2eVerdict::kOk;
}

E2eVerdict E2eReceiver::check_fresh(std::int64_t tick) {
  if (!has_ok_ || tick - last_ok_tick_ > cfg_.max_age_ticks) return count(E2eVerdict::kStale);
  return E2eVerdict::kOk;
}

}  // namespace flexarm::can
