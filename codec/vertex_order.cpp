#include "codec/vertex_order.h"

#include "common/bytes.h"
#include "common/zstd.h"

namespace mocast {

std::vector<uint8_t> write_vertex_order(const std::vector<uint32_t>& new_to_old) {
  ByteWriter w;
  int64_t previous = -1;
  for (uint32_t v : new_to_old) {
    w.svarint(int64_t(v) - previous - 1);  // identity order codes as all zeros
    previous = v;
  }
  return zstd_compress(w.data().data(), w.size(), 19);
}

StatusOr<std::vector<uint32_t>> read_vertex_order(const uint8_t* data, size_t size, uint32_t num_vertices) {
  // A varint of a 32-bit delta is at most 5 bytes.
  MOCAST_ASSIGN_OR_RETURN(const std::vector<uint8_t> raw,
                          zstd_decompress_at_most(data, size, size_t(num_vertices) * 5 + 16, "VORD"));
  ByteReader r(raw);
  std::vector<uint32_t> order(num_vertices);
  std::vector<bool> seen(num_vertices, false);
  int64_t previous = -1;
  for (uint32_t& v : order) {
    int64_t delta = 0;
    MOCAST_RETURN_IF_ERROR(r.svarint(delta, "VORD delta"));
    const int64_t value = previous + 1 + delta;
    if (value < 0 || value >= int64_t(num_vertices) || seen[size_t(value)]) {
      return make_error(ErrorCode::kCorrupt, "VORD: not a permutation");
    }
    seen[size_t(value)] = true;
    v = uint32_t(value);
    previous = value;
  }
  return order;
}

}  // namespace mocast
