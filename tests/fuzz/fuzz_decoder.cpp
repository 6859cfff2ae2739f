// libFuzzer target: arbitrary bytes into the .mocast decoder (issue 4: "safe on untrusted
// bytes"). Built only with MOCAST_BUILD_FUZZERS (clang); run by scripts/fuzz.sh.
//
// Checks, beyond "no crash, no sanitizer report":
// - the progressive path as a client drives it: ProgressiveDecoder::open() on the whole input,
//   then add_chunk() for every CHNK section the index lists, clipped to the bytes present (a
//   truncated transfer), then reconstruct(); the result has the shape the header declares;
// - a quarter of the inputs open() took (by a hash of the bytes, so a crash reproduces) also
//   go through decode_file(), and when it succeeds the two decodes must agree bit for bit
//   (positions and triangles): the GFT basis rebuild must not depend on thread scheduling or
//   uninitialised memory;
// - another quarter of them are decoded once more with frame skipping k1 = 2, k2 = 3: the
//   fill-from-nearest-frame path on unfiltered chunks.
// Every decode costs a basis rebuild (dense eigensolves, slow under the sanitizers), so the
// extra decodes are sampled rather than done for every input.
//
// Speed: every decode runs on one thread pool of one thread made once (DecoderOptions::pool),
// so no run starts threads; seeds are small (tests/fuzz/gen_fuzz_corpus.cpp).
//
// Structure-aware mutation (LLVMFuzzerCustomMutator): three mutants in four take the container
// apart into its sections, mutate one section's bytes (or drop, duplicate or swap sections)
// and lay the container out again with write_container, so offsets, lengths and CRCs are right
// and the mutant reaches the section parsers instead of stopping at a checksum; the fourth is
// libFuzzer's plain byte mutation, for the container's own checks.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <random>
#include <utility>

#include "codec/container.h"
#include "codec/decoder.h"
#include "common/animation.h"
#include "common/thread_pool.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_decoder: %s\n", what);
  std::abort();
}

bool same(const mocast::Animation& a, const mocast::Animation& b) {
  return a.num_vertices == b.num_vertices && a.num_frames == b.num_frames && a.triangles == b.triangles &&
         a.positions.size() == b.positions.size() &&
         // Bitwise, so that NaNs from a hostile stream still compare.
         std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(float)) == 0;
}

void check_shape(const mocast::Animation& a) {
  if (a.positions.size() != size_t(a.num_vertices) * a.num_frames * 3) fail("positions do not match N * F");
  for (uint32_t index : a.triangles)
    if (index >= a.num_vertices) fail("triangle index out of range");
}

uint32_t fnv1a(const uint8_t* data, size_t size) {
  uint32_t h = 2166136261u;
  for (size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 16777619u;
  return h;
}

// Returns whether open() succeeded; `out` holds the reconstruction then.
bool progressive(const uint8_t* data, size_t size, const mocast::DecoderOptions& options,
                 mocast::Animation& out) {
  // The size a client would fetch first; exercised for its own bounds checks.
  (void)mocast::ProgressiveDecoder::base_packet_size(data, size);
  mocast::ProgressiveDecoder decoder;
  if (!decoder.open(data, size, options).ok()) return false;
  const mocast::ContainerIndex& index = decoder.index();
  while (!decoder.stream_ended() && decoder.chunks_received() < index.chunk_sections.size()) {
    const mocast::SectionEntry& e = index.sections[index.chunk_sections[decoder.chunks_received()]];
    if (e.offset >= size) break;
    const size_t length = size_t(std::min<uint64_t>(e.length, size - e.offset));
    if (!decoder.add_chunk(data + e.offset, length).ok()) break;
  }
  decoder.reconstruct(out);
  check_shape(out);
  if (out.num_vertices != decoder.header().num_vertices || out.num_frames != decoder.header().num_frames)
    fail("reconstruction shape differs from the header");
  return true;
}

}  // namespace

mocast::ThreadPool& pool() {
  static mocast::ThreadPool one(1);
  return one;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  std::minstd_rand rng(seed);
  auto index = mocast::read_container_index(data, size);
  if (!index.ok() || index->sections.empty() || rng() % 4 == 0) return LLVMFuzzerMutate(data, size, max_size);
  std::vector<std::pair<uint32_t, std::vector<uint8_t>>> sections;
  for (const mocast::SectionEntry& e : index->sections) {
    if (e.offset > size || e.length > size - e.offset) return LLVMFuzzerMutate(data, size, max_size);
    sections.push_back({e.type, std::vector<uint8_t>(data + e.offset, data + e.offset + e.length)});
  }
  const size_t k = rng() % sections.size();
  switch (rng() % 16) {
    case 0:  // drop a section
      if (sections.size() > 1) sections.erase(sections.begin() + std::ptrdiff_t(k));
      break;
    case 1:  // duplicate one
      sections.insert(sections.begin() + std::ptrdiff_t(k), sections[k]);
      break;
    case 2:  // swap two
      std::swap(sections[k], sections[rng() % sections.size()]);
      break;
    default: {  // mutate one section's bytes, room to grow by up to what max_size allows
      std::vector<uint8_t>& bytes = sections[k].second;
      const size_t used = size - bytes.size();
      const size_t limit = max_size > used ? max_size - used : 0;
      const size_t old_size = bytes.size();
      bytes.resize(std::max<size_t>(std::min(limit, old_size + 64), 1));
      const size_t n = LLVMFuzzerMutate(bytes.data(), std::min(old_size, bytes.size()), bytes.size());
      bytes.resize(n);
    }
  }
  const std::vector<uint8_t> out = mocast::write_container(sections);
  if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocast::DecoderOptions options;
  options.pool = &pool();
  mocast::Animation second;
  const bool opened = progressive(data, size, options, second);
  const uint32_t hash = fnv1a(data, size);
  // decode_file() is open() plus add_chunk() until the bytes end, stopping at the first error;
  // when it succeeded, the progressive loop (which does the same) must agree bit for bit.
  // One opened input in four goes through it too (chosen by the hash, so a finding
  // reproduces): each decode costs a basis rebuild, and the two paths share everything but the
  // loop. An input open() refused is not decoded again: decode_file() begins with the same
  // open() on the same bytes, so it can only fail too.
  if (opened && (hash & 3) == 1) {
    const std::vector<uint8_t> file(data, data + size);
    mocast::DecodeLimits limits;
    limits.options.pool = &pool();
    auto first = mocast::decode_file(file, limits);
    if (first.ok()) check_shape(*first);
    if (first.ok() && !same(*first, second)) fail("two decodes of the same bytes differ");
  }
  if (opened && (hash & 3) == 0) {
    options.skip = {2, 3};
    mocast::Animation skipped;
    progressive(data, size, options, skipped);
  }
  return 0;
}
