// The VORD section: the permutation from the coded vertex numbering (connectivity traversal
// order) back to the input's order, so a decoded animation lines up with its original.
#pragma once

#include <cstdint>
#include <vector>

#include "common/status.h"

namespace mocast {

// new_to_old[coded index] = original index; delta coded, zstd compressed.
std::vector<uint8_t> write_vertex_order(const std::vector<uint32_t>& new_to_old);
// Checks that the result is a permutation of 0..num_vertices-1.
StatusOr<std::vector<uint32_t>> read_vertex_order(const uint8_t* data, size_t size, uint32_t num_vertices);

}  // namespace mocast
