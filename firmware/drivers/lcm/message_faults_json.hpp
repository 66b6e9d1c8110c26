#pragma once
// The message faults a sender injected, for its stats file: {"<prefix>drop": n, ...}, every
// fate but pass that happened (init and shutdown only: allocates).

#include <string>

#include "drivers/lcm/message_faults.hpp"
#include "platform/json_file.hpp"

namespace flexarm {

inline nlohmann::json fates_json(const char* prefix, const MessageFaults& f) {
  nlohmann::json j = nlohmann::json::object();
  for (int i = 1; i < kMessageFates; ++i)
    if (f.counts()[i] > 0) j[std::string(prefix) + to_string(static_cast<MessageFate>(i))] = f.counts()[i];
  return j;
}

}  // namespace flexarm
