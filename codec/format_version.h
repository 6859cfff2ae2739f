// The container format's identity: magic and version, separate from the program's version.
// codec/FORMAT.md is the specification; a change to the bitstream bumps these.
#pragma once

#include <cstdint>
#include <string>

namespace mocast {

// "MOCAST\r\n": the \r\n catches text-mode transfers that mangle line endings.
inline constexpr uint8_t kContainerMagic[8] = {'M', 'O', 'C', 'A', 'S', 'T', '\r', '\n'};
inline constexpr uint16_t kFormatMajor = 5;  // a decoder refuses a newer major
inline constexpr uint16_t kFormatMinor = 0;  // a newer minor only adds ignorable sections

// "5.0"
std::string format_version_string();

}  // namespace mocast
