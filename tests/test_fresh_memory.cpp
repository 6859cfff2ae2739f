// Zero-filled huge-page buffers and the huge-page advice for reserved vectors
// (common/fresh_memory.h): contents, alignment, ownership; the advice never changes contents.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "common/fresh_memory.h"

using namespace mocast;

namespace {
constexpr size_t kHugePage = size_t(2) << 20;
bool all_zero(const uint8_t* p, size_t n) { return std::all_of(p, p + n, [](uint8_t b) { return b == 0; }); }
}  // namespace

TEST_CASE("zeroed buffer: empty, small and huge-page sizes are zero-filled and writable", "[memory]") {
  const ZeroedBuffer empty;
  CHECK(empty.data() == nullptr);
  CHECK(empty.size() == 0);
  CHECK(ZeroedBuffer(0).data() == nullptr);
  for (size_t size : {size_t(1), size_t(4095), size_t(4097), kHugePage - 1, kHugePage, 3 * kHugePage + 12345}) {
    ZeroedBuffer buffer(size);
    REQUIRE(buffer.data() != nullptr);
    CHECK(buffer.size() == size);
    CHECK(all_zero(buffer.data(), size));
    if (size >= kHugePage) CHECK(reinterpret_cast<uintptr_t>(buffer.data()) % kHugePage == 0);
    std::fill(buffer.data(), buffer.data() + size, uint8_t(0xAB));
    CHECK(std::all_of(buffer.data(), buffer.data() + size, [](uint8_t b) { return b == 0xAB; }));
  }
}

TEST_CASE("zeroed buffer moves its memory", "[memory]") {
  ZeroedBuffer a(3 * kHugePage);
  a.data()[5] = 7;
  uint8_t* const memory = a.data();
  ZeroedBuffer b(std::move(a));
  CHECK(a.data() == nullptr);
  CHECK(a.size() == 0);
  CHECK(b.data() == memory);
  CHECK(b.data()[5] == 7);
  ZeroedBuffer c(100);
  c = std::move(b);
  CHECK(c.data() == memory);
  CHECK(c.size() == 3 * kHugePage);
  CHECK(c.data()[5] == 7);
}

TEST_CASE("huge-page advice on a reserved vector keeps its contents", "[memory]") {
  std::vector<float> v;
  v.reserve(3 * kHugePage / sizeof(float));
  advise_huge_pages(v.data(), v.capacity() * sizeof(float));
  v.assign(v.capacity(), 1.5f);
  CHECK(std::all_of(v.begin(), v.end(), [](float x) { return x == 1.5f; }));
  // Ranges without a whole 2 MiB page are left alone.
  float small[16] = {};
  advise_huge_pages(small, sizeof(small));
  advise_huge_pages(nullptr, 0);
  CHECK(small[0] == 0.0f);
}
