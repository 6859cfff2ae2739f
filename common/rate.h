// Bandwidth values of the command lines, in bits per second as the protocol's bandwidth_bps
// fields and the throttles take them: "4.49M" = 4 490 000, suffixes k, M, G (powers of 1000),
// optional "bps"/"bit/s".
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

namespace mocast {

// nullopt for anything that is not a finite non-negative number with an optional suffix.
inline std::optional<uint64_t> parse_rate(const std::string& text) {
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (...) {
    return std::nullopt;
  }
  std::string rest = text.substr(used);
  for (const char* unit : {"bps", "bit/s", "b/s"}) {
    const std::string u(unit);
    if (rest.size() >= u.size() && rest.compare(rest.size() - u.size(), u.size(), u) == 0) {
      rest.erase(rest.size() - u.size());
      break;
    }
  }
  double scale = 1;
  if (rest == "k" || rest == "K") scale = 1e3;
  else if (rest == "M" || rest == "m") scale = 1e6;
  else if (rest == "G" || rest == "g") scale = 1e9;
  else if (!rest.empty()) return std::nullopt;
  value *= scale;
  if (!std::isfinite(value) || value < 0 || value > 1e15) return std::nullopt;
  return uint64_t(std::llround(value));
}

}  // namespace mocast
