// The codec end to end on the built-in sample: round trips with explicit error bounds,
// embeddedness, the rate-distortion table, basis identity, determinism, truncation and
// malformed input; and the frame-skipping KG on a real sequence (cow).
#include <catch2/catch.hpp>
#include <cstring>
#include <random>

#include "codec/chunk_filter.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "codec/format_version.h"
#include "codec/gft.h"
#include "codec/mesh_graph.h"
#include "codec/stream_description.h"
#include "codec/stream_header.h"
#include "codec/trajectory_basis.h"
#include "common/bytes.h"
#include "common/io.h"
#include "common/metrics.h"
#include "common/sample.h"
#include "tests/fixtures.h"

using namespace mocast;
using test::walker48;

namespace {

EncodeOptions small_options() {
  EncodeOptions o;
  o.analysis.clusters = 3;
  o.analysis.segments = 4;
  o.analysis.max_segment_size = 256;
  return o;
}

const std::vector<uint8_t>& small_file() {
  static const std::vector<uint8_t> file = [] {
    auto encoded = encode_animation(walker48(), small_options());
    REQUIRE(encoded.ok());
    return *encoded;
  }();
  return file;
}

}  // namespace

TEST_CASE("complete stream meets the quantisation error bound", "[codec]") {
  EncodeReport report;
  auto encoded = encode_animation(walker48(), small_options(), &report);
  REQUIRE(encoded.ok());
  auto decoded = decode_file(*encoded);
  REQUIRE(decoded.ok());
  auto m = compare_animations(walker48(), *decoded);
  REQUIRE(m.ok());
  // Default step is 0.0005 of the diagonal: per coordinate the error is at most step / 2 plus
  // float rounding, so the max vertex error is bounded by sqrt(3) * step / 2 per coefficient
  // vector... in the vertex domain the bound is looser (an orthonormal transform spreads it),
  // so bound the RMS, which is preserved exactly: RMS <= step / sqrt(12) * sqrt(3).
  REQUIRE(m->rms_error <= 0.0005 * 0.5 + 1e-6);
  REQUIRE(m->kg_error < 0.5);
  REQUIRE(report.kg_error == Approx(m->kg_error).epsilon(1e-3).margin(1e-4));
  REQUIRE(report.chunks >= 3);
  REQUIRE(report.bpvf > 0);
  REQUIRE(decoded->triangles.size() == walker48().triangles.size());
}

TEST_CASE("every chunk lowers the error, and the table says by how much", "[codec]") {
  const auto& file = small_file();
  ProgressiveDecoder decoder;
  REQUIRE(decoder.open(file.data(), file.size()).ok());
  REQUIRE(decoder.rd_table().size() == decoder.index().chunk_sections.size());
  double previous = 1e9;
  test::decode_chunk_by_chunk(decoder, file, [&](uint32_t c, const Animation& decoded) {
    const double kg = kg_error(walker48(), decoded);
    INFO("KG " << kg);
    REQUIRE(kg <= previous + 1e-9);
    REQUIRE(double(decoder.rd_table()[c].kg_error) == Approx(kg).epsilon(1e-3).margin(1e-4));
    previous = kg;
  });
  REQUIRE(decoder.stream_ended());
  // The base packet alone already gives a recognisable animation.
  REQUIRE(decoder.rd_table().front().kg_error < 60.0f);
  REQUIRE(decoder.rd_table().back().kg_error < 0.5f);
}

TEST_CASE("encoding is deterministic", "[codec]") {
  auto again = encode_animation(walker48(), small_options());
  REQUIRE(again.ok());
  REQUIRE(*again == small_file());
}

TEST_CASE("the decoder's GFT basis is identical to the encoder's", "[codec][gft]") {
  const Animation& anim = walker48();
  const VertexAdjacency adjacency = build_vertex_adjacency(anim.num_vertices, anim.triangles);
  std::vector<uint32_t> segment;
  for (uint32_t v = 0; v < 200; ++v) segment.push_back(v);
  const SegmentBasis a = build_segment_basis(adjacency, segment);
  const SegmentBasis b = build_segment_basis(adjacency, segment);
  REQUIRE(b.vectors.rows() == a.vectors.rows());
  REQUIRE(std::memcmp(b.vectors.data(), a.vectors.data(), sizeof(float) * size_t(a.vectors.size())) == 0);
  // Orthonormal, ascending eigenvalues, first eigenvalue ~0 for a connected piece.
  const Eigen::MatrixXd gram = a.vectors.cast<double>().transpose() * a.vectors.cast<double>();
  REQUIRE((gram - Eigen::MatrixXd::Identity(gram.rows(), gram.cols())).cwiseAbs().maxCoeff() < 1e-4);
  for (size_t i = 1; i < a.eigenvalues.size(); ++i) REQUIRE(a.eigenvalues[i] >= a.eigenvalues[i - 1]);
}

TEST_CASE("shared bases built in the background equal the direct ones; an unfinished build stops", "[codec][gft]") {
  const Animation& anim = walker48();
  const VertexAdjacency adjacency = build_vertex_adjacency(anim.num_vertices, anim.triangles);
  // Distinct and repeated vertex sets of several sizes.
  std::vector<std::vector<uint32_t>> sets(4);
  for (uint32_t v = 0; v < 120; ++v) sets[v % 3].push_back(v);
  for (uint32_t v = 0; v < 60; ++v) sets[3].push_back(v);
  const std::vector<const std::vector<uint32_t>*> segments = {&sets[0], &sets[3], &sets[1], &sets[0], &sets[2], &sets[3]};
  ThreadPool serial(1);
  const SharedBases direct = build_shared_bases(adjacency, segments, serial);
  REQUIRE(direct.bases.size() == 4);
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    SharedBasesBuild build(adjacency, segments, pool);
    const SharedBases background = build.finish();
    CHECK(build.seconds() > 0);
    CHECK(background.basis_of_segment == direct.basis_of_segment);
    REQUIRE(background.bases.size() == direct.bases.size());
    for (size_t b = 0; b < direct.bases.size(); ++b) {
      const Eigen::MatrixXf& x = background.bases[b].vectors;
      const Eigen::MatrixXf& y = direct.bases[b].vectors;
      REQUIRE(x.size() == y.size());
      CHECK(std::memcmp(x.data(), y.data(), sizeof(float) * size_t(x.size())) == 0);
    }
  }
  ThreadPool pool(2);
  { SharedBasesBuild abandoned(adjacency, segments, pool); }  // must neither hang nor crash
}

TEST_CASE("repeated eigenvalues get a canonical basis", "[gft]") {
  // A 4-cycle has eigenvalues 0, 2, 2, 4: the 2-dimensional eigenspace must come out the same
  // whatever order the vertices are labelled in... here: the same twice, orthonormal, and the
  // sign rule holds for every vector.
  VertexAdjacency cycle;
  cycle.offsets = {0, 2, 4, 6, 8};
  cycle.neighbors = {1, 3, 0, 2, 1, 3, 0, 2};
  const std::vector<uint32_t> all = {0, 1, 2, 3};
  const SegmentBasis basis = build_segment_basis(cycle, all);
  REQUIRE(basis.eigenvalues[1] == Approx(2.0));
  REQUIRE(basis.eigenvalues[2] == Approx(2.0));
  for (int k = 0; k < 4; ++k) {
    // The format's sign rule: the lowest index among the entries of largest magnitude
    // (within a relative 1e-9) is positive.
    const Eigen::VectorXf v = basis.vectors.col(k);
    const float max_abs = v.cwiseAbs().maxCoeff();
    Eigen::Index arg = 0;
    while (std::abs(v(arg)) < max_abs * (1 - 1e-4f)) ++arg;
    REQUIRE(v(arg) > 0);
  }
  const Eigen::MatrixXd gram = basis.vectors.cast<double>().transpose() * basis.vectors.cast<double>();
  REQUIRE((gram - Eigen::MatrixXd::Identity(4, 4)).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("every prefix decodes to a coarser animation or fails cleanly", "[codec][truncation]") {
  const auto& file = small_file();
  auto index = read_container_index(file.data(), file.size());
  REQUIRE(index.ok());
  const size_t base = size_t(index->base_end);
  // Below the base: a clean kTruncated (or another specific error). From the base on: success.
  // Every length through the header and index, then a few hundred through the base packet
  // and the chunks, always including the lengths just around the base's end.
  const size_t header = size_t(index->header_bytes);
  const size_t base_stride = std::max<size_t>(1, base / 200);
  const size_t stride = std::max<size_t>(1, file.size() / 300);
  std::vector<size_t> lengths;
  for (size_t n = 0; n <= header; ++n) lengths.push_back(n);
  for (size_t n = header; n < base; n += base_stride) lengths.push_back(n);
  for (size_t n = base - 2; n <= base + 2; ++n) lengths.push_back(n);
  for (size_t n = base; n <= file.size(); n += stride) lengths.push_back(n);
  lengths.push_back(file.size());
  for (size_t length : lengths) {
    std::vector<uint8_t> prefix(file.begin(), file.begin() + std::ptrdiff_t(std::max<size_t>(length, 1)));
    auto decoded = decode_file(prefix);
    if (length < base) {
      REQUIRE_FALSE(decoded.ok());
    } else {
      INFO("prefix " << length);
      REQUIRE(decoded.ok());
    }
  }
}

TEST_CASE("a longer prefix is never worse", "[codec][truncation]") {
  const auto& file = small_file();
  auto index = read_container_index(file.data(), file.size());
  REQUIRE(index.ok());
  double previous = 1e9;
  for (int i = 0; i <= 10; ++i) {
    const size_t length = size_t(index->base_end) + (file.size() - size_t(index->base_end)) * size_t(i) / 10;
    DecodeLimits limits;
    limits.max_bytes = length;
    auto decoded = decode_file(file, limits);
    REQUIRE(decoded.ok());
    const double kg = kg_error(walker48(), *decoded);
    REQUIRE(kg <= previous + 1e-9);
    previous = kg;
  }
}

TEST_CASE("malformed containers are rejected with specific errors", "[codec][reject]") {
  const auto& file = small_file();
  SECTION("bad magic") {
    auto bad = file;
    bad[0] = 'X';
    auto r = decode_file(bad);
    REQUIRE(r.status().code() == ErrorCode::kParse);
  }
  SECTION("future major version") {
    auto bad = file;
    bad[8] = uint8_t(kFormatMajor + 1);
    auto r = decode_file(bad);
    REQUIRE(r.status().code() == ErrorCode::kVersion);
  }
  SECTION("index CRC") {
    auto bad = file;
    bad[kContainerFixedHeader + 5] ^= 0x40;
    auto r = decode_file(bad);
    REQUIRE(r.status().code() == ErrorCode::kCorrupt);
  }
  SECTION("section CRC") {
    auto bad = file;
    auto index = read_container_index(file.data(), file.size());
    const SectionEntry* meta = index->find(kSectionMaps);
    bad[size_t(meta->offset) + 2] ^= 0x10;
    auto r = decode_file(bad);
    REQUIRE(r.status().code() == ErrorCode::kCorrupt);
  }
  SECTION("a section count larger than the data") {
    auto bad = file;
    const uint32_t count = 4000;
    std::memcpy(bad.data() + 12, &count, 4);
    auto r = decode_file(bad);
    REQUIRE_FALSE(r.ok());
    REQUIRE((r.status().code() == ErrorCode::kTruncated || r.status().code() == ErrorCode::kCorrupt));
  }
  SECTION("a section count beyond the hard limit") {
    auto bad = file;
    const uint32_t count = 1u << 30;
    std::memcpy(bad.data() + 12, &count, 4);
    auto r = decode_file(bad);
    REQUIRE(r.status().code() == ErrorCode::kLimit);
  }
}

TEST_CASE("frame skipping fills skipped frames from the same segment", "[codec][skip]") {
  const auto& file = small_file();
  DecodeLimits all;
  auto full = decode_file(file, all);
  DecodeLimits skip;
  skip.options.skip = {2, 4};
  auto skipped = decode_file(file, skip);
  REQUIRE(full.ok());
  REQUIRE(skipped.ok());
  const double kg_full = kg_error(walker48(), *full);
  const double kg_skip = kg_error(walker48(), *skipped);
  REQUIRE(kg_skip >= kg_full);
  REQUIRE(kg_skip < 100.0);  // filled frames are near their neighbours, not garbage
}

TEST_CASE("a target rate is met from below, a target KG error from below", "[codec][target]") {
  EncodeOptions o = small_options();
  o.target_bpvf = 0.8;
  EncodeReport report;
  auto encoded = encode_animation(walker48(), o, &report);
  REQUIRE(encoded.ok());
  REQUIRE(report.bpvf <= 0.8);
  REQUIRE(report.bpvf > 0.6);  // and not far below: the bisection stops within 2 % in step

  EncodeOptions k = small_options();
  k.target_kg = 0.3;
  auto by_quality = encode_animation(walker48(), k, &report);
  REQUIRE(by_quality.ok());
  auto decoded = decode_file(*by_quality);
  REQUIRE(decoded.ok());
  const double kg = kg_error(walker48(), *decoded);
  REQUIRE(kg <= 0.3 * 1.001);
  REQUIRE(kg > 0.2);
}

TEST_CASE("a block's lane is sent exactly when the block is", "[codec][skip]") {
  auto description = describe_stream(small_file().data(), small_file().size());
  REQUIRE(description.ok());
  const StreamLayout& layout = description->layout;
  std::vector<uint32_t> blocks_per_lane(kLaneCount, 0);
  for (const Block& block : layout.blocks) ++blocks_per_lane[lane_of_block(layout, block)];
  REQUIRE(blocks_per_lane[0] > 0);  // the sample has drastic, gentle and steady segments
  REQUIRE(std::count(blocks_per_lane.begin(), blocks_per_lane.end(), 0u) < int(kLaneCount) - 3);
  for (uint32_t k1 : {1u, 2u, 3u, 4u, 8u, 200u}) {
    for (uint32_t k2 : {1u, 2u, 5u, 16u, 128u, 1000u}) {
      const FrameSkip skip{k1, k2};
      for (const Block& block : layout.blocks) {
        INFO("k1 " << k1 << " k2 " << k2 << " group " << block.group << " mode " << block.mode << " level " << block.level);
        REQUIRE(is_lane_sent(lane_of_block(layout, block), skip) == is_block_sent(layout, block, skip));
      }
    }
  }
}

TEST_CASE("malformed chunk lanes are rejected with specific errors", "[codec][reject]") {
  const auto& file = small_file();
  auto index = read_container_index(file.data(), file.size());
  REQUIRE(index.ok());
  REQUIRE(index->chunk_sections.size() >= 2);
  const SectionEntry& entry = index->sections[index->chunk_sections[1]];
  const uint8_t* original = file.data() + entry.offset;
  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  const auto units = description->layout.units().size();
  auto header = read_chunk_header(original, size_t(entry.length), units);
  REQUIRE(header.ok());
  // The chunk's lanes, to rebuild variants of it. Variants are marked filtered (for k1 = 2,
  // k2 = 4), which the decoder cannot check by CRC: only the lane checks stand in the way.
  std::vector<std::vector<uint8_t>> lanes(kLaneCount);
  const uint8_t* at = original + header->data_offset;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    lanes[lane].assign(at, at + header->lane_bytes[lane]);
    at += header->lane_bytes[lane];
  }
  ChunkHeader filtered = *header;
  filtered.flags = kChunkFiltered;
  filtered.k1 = 2;
  filtered.k2 = 4;
  const FrameSkip skip{2, 4};
  auto decode_variant = [&](const std::vector<uint8_t>& payload) {
    ProgressiveDecoder decoder;
    DecoderOptions options;
    options.skip = skip;
    REQUIRE(decoder.open(file.data(), file.size(), options).ok());
    return decoder.add_chunk(payload.data(), payload.size());
  };
  std::vector<std::vector<uint8_t>> kept = lanes;
  uint32_t dropped = 0;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    if (!is_lane_sent(lane, skip)) {
      dropped += !kept[lane].empty();
      kept[lane].clear();
    }
  }
  REQUIRE(dropped > 0);
  SECTION("the well-formed filtered chunk decodes") {
    REQUIRE(decode_variant(write_chunk(filtered, kept)).ok());
  }
  SECTION("a filtered chunk carrying a lane its k1/k2 exclude") {
    // One excluded lane back in (the smallest, so that the chunk stays shorter than the
    // original and passes the length check).
    uint32_t back = kLaneCount;
    for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
      if (!is_lane_sent(lane, skip) && !lanes[lane].empty() &&
          (back == kLaneCount || lanes[lane].size() < lanes[back].size())) {
        back = lane;
      }
    }
    auto with_excluded = kept;
    with_excluded[back] = lanes[back];
    const auto payload = write_chunk(filtered, with_excluded);
    REQUIRE(payload.size() <= entry.length);
    const Status st = decode_variant(payload);
    REQUIRE(st.code() == ErrorCode::kCorrupt);
    REQUIRE_THAT(st.message(), Catch::Contains("do not receive"));
  }
  SECTION("bytes after the last lane") {
    auto payload = write_chunk(filtered, kept);
    payload.push_back(0x55);
    REQUIRE(decode_variant(payload).code() == ErrorCode::kCorrupt);
  }
  SECTION("a lane longer than the chunk") {
    auto payload = write_chunk(filtered, kept);
    payload.resize(payload.size() - 3);
    const Status st = decode_variant(payload);
    REQUIRE(st.code() == ErrorCode::kCorrupt);
    REQUIRE_THAT(st.message(), Catch::Contains("runs past"));
  }
  SECTION("a lane with bytes but no units") {
    uint32_t empty_lane = kLaneCount;
    for (uint32_t lane = 0; lane < kLaneCount && empty_lane == kLaneCount; ++lane) {
      if (is_lane_sent(lane, skip) && kept[lane].empty()) empty_lane = lane;
    }
    REQUIRE(empty_lane < kLaneCount);  // the sample's chunk 1 has sent lanes without units
    kept[empty_lane] = {1, 2, 3, 4, 5};
    const Status st = decode_variant(write_chunk(filtered, kept));
    REQUIRE(st.code() == ErrorCode::kCorrupt);
    REQUIRE_THAT(st.message(), Catch::Contains("no units"));
  }
}

TEST_CASE("automatic K and S code no worse than each candidate alone, deterministically", "[codec][rd]") {
  EncodeOptions o;  // K and S automatic
  o.target_kg = 0.5;
  EncodeReport report;
  auto automatic = encode_animation(walker48(), o, &report);
  REQUIRE(automatic.ok());
  REQUIRE(report.candidates.size() >= 3);  // one cluster, the proposal, other S values
  const EncodeReport::Candidate& chosen = report.candidates[report.chosen_candidate];
  CHECK(report.clusters == chosen.clusters);
  CHECK(report.segments == chosen.segments);
  CHECK(report.kmeans_segments == chosen.kmeans_segments);
  CHECK(report.kg_error <= 0.5 * 1.001);
  for (const EncodeReport::Candidate& candidate : report.candidates) {
    CHECK(chosen.draft_bytes <= candidate.draft_bytes);
    EncodeOptions fixed = o;
    fixed.analysis.clusters = int(candidate.clusters);
    fixed.analysis.segments = int(candidate.kmeans_segments);
    EncodeReport alone;
    REQUIRE(encode_animation(walker48(), fixed, &alone).ok());
    REQUIRE(alone.candidates.size() == 1);
    CHECK(alone.segments == candidate.segments);
    // Alone, the step search starts from the whole range; in the automatic choice it starts
    // next to the best step so far. Both stop within 1 % of the exact step, which moves the
    // size by less than that.
    CHECK(double(report.bytes) <= 1.01 * double(alone.bytes));
  }
  auto again = encode_animation(walker48(), o);
  REQUIRE(again.ok());
  CHECK(*again == *automatic);
}

TEST_CASE("the KG of a frame-skipping session is what it decodes to", "[codec][skip]") {
  const auto& file = small_file();
  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  const auto full_table = description->rd_table;
  for (const FrameSkip skip : {FrameSkip{2, 4}, FrameSkip{4, 8}, FrameSkip{1, 2}}) {
    auto table = frame_skip_kg_table(file, skip);
    REQUIRE(table.ok());
    REQUIRE(table->size() == full_table.size());
    for (uint32_t c = 0; c < table->size(); ++c) {
      DecodeLimits limits;
      limits.max_chunks = c + 1;
      limits.options.skip = skip;
      auto decoded = decode_file(file, limits);
      REQUIRE(decoded.ok());
      const double truth = kg_error(walker48(), *decoded);
      INFO("k1 " << skip.k1 << " k2 " << skip.k2 << " chunk " << c << ": table " << (*table)[c] << ", decoded " << truth);
      REQUIRE((*table)[c] >= full_table[c].kg_error);
      REQUIRE((*table)[c] == Approx(truth).epsilon(0.05));
    }
  }
  auto unskipped = frame_skip_kg_table(file, FrameSkip{});
  REQUIRE(unskipped.ok());
  for (uint32_t c = 0; c < unskipped->size(); ++c) REQUIRE((*unskipped)[c] == full_table[c].kg_error);
}

TEST_CASE("the KG a frame-skipping session reports is within 2 % of its decoded error on cow", "[codec][skip][data]") {
  // The claim README.md, codec/FORMAT.md and decoder.h make for frame_skip_kg_table, on a real
  // sequence encoded as mocast-server encodes it (every option at its default).
  auto cow = read_animation(std::string(MOCAST_TEST_DATA_DIR) + "/pcow");
  INFO(cow.status().to_string());
  REQUIRE(cow.ok());
  auto file = encode_animation(*cow, EncodeOptions{});
  REQUIRE(file.ok());
  for (const FrameSkip skip : {FrameSkip{2, 4}, FrameSkip{4, 8}}) {
    auto table = frame_skip_kg_table(*file, skip);
    REQUIRE(table.ok());
    for (uint32_t c = 0; c < table->size(); ++c) {
      DecodeLimits limits;
      limits.max_chunks = c + 1;
      limits.options.skip = skip;
      auto decoded = decode_file(*file, limits);
      REQUIRE(decoded.ok());
      const double truth = kg_error(*cow, *decoded);
      INFO("k1 " << skip.k1 << " k2 " << skip.k2 << " chunk " << c << ": table " << (*table)[c] << ", decoded "
                 << truth);
      CHECK((*table)[c] == Approx(truth).epsilon(0.02));
    }
  }
}

TEST_CASE("a partial trajectory eigensolve gives the dense solve's modes above its floor", "[codec][trajectory]") {
  // Singular values 100 * 0.9^j (distinct), random orthonormal factors: n < 3F and n > 3F, so
  // both Gram matrices are tried.
  for (const auto& [n, m] : {std::pair<int, int>{300, 600}, std::pair<int, int>{640, 300}}) {
    std::srand(7);
    const Eigen::Index r = std::min(n, m);
    const Eigen::MatrixXd u = Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::MatrixXd::Random(n, r)).householderQ() *
                              Eigen::MatrixXd::Identity(n, r);
    const Eigen::MatrixXd w = Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::MatrixXd::Random(m, r)).householderQ() *
                              Eigen::MatrixXd::Identity(m, r);
    Eigen::VectorXd s(r);
    for (Eigen::Index j = 0; j < r; ++j) s(j) = 100 * std::pow(0.9, double(j));
    const Eigen::MatrixXd g = u * s.asDiagonal() * w.transpose();
    const PrincipalTrajectories dense = principal_trajectories(g, 4096);
    const double floor = 0.5;  // about 50 modes
    const PrincipalTrajectories partial = principal_trajectories(g, 4096, 1e-7, floor);
    INFO("n " << n << " 3F " << m << ": dense " << dense.sigma.size() << " modes, partial " << partial.sigma.size());
    REQUIRE(dense.covered == 0);
    REQUIRE(partial.covered > 0);
    REQUIRE(partial.covered < floor);
    REQUIRE(partial.sigma.size() < dense.sigma.size());
    // Below the floor the dense solve itself is accurate only to eps * sigma_max^2 / sigma^2.
    for (Eigen::Index j = 0; j < partial.sigma.size() && partial.sigma(j) >= floor; ++j) {
      REQUIRE(partial.sigma(j) == Approx(dense.sigma(j)).epsilon(1e-9));
      REQUIRE(partial.directions.col(j).sum() >= 0);
      REQUIRE((partial.directions.col(j) - dense.directions.col(j)).cwiseAbs().maxCoeff() < 1e-6);
    }
  }
}

TEST_CASE("MAPS coded against the mesh reads back to the bytes it was written from; cut or damaged it fails cleanly",
          "[codec][reject]") {
  const std::vector<uint8_t>& file = small_file();
  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  const SectionEntry& entry = *description->index.find(kSectionMaps);
  const std::vector<uint8_t> bytes(file.begin() + std::ptrdiff_t(entry.offset),
                                   file.begin() + std::ptrdiff_t(entry.offset + entry.length));
  auto maps = read_maps(bytes.data(), bytes.size(), description->header, description->adjacency);
  REQUIRE(maps.ok());
  CHECK(maps->labels.size() == 3);  // small_options: 3 clusters
  CHECK(maps->block_top_plane.size() == description->layout.blocks.size());
  CHECK(write_maps(*maps, description->adjacency) == bytes);

  // The coder's flush may leave the last byte or two undetermining; any shorter cut is an error.
  for (size_t cut = 0; cut + 2 < bytes.size(); cut += 1 + cut / 8) {
    INFO("cut at " << cut << " of " << bytes.size());
    auto r = read_maps(bytes.data(), cut, description->header, description->adjacency);
    REQUIRE(!r.ok());
    CHECK(r.status().code() == ErrorCode::kCorrupt);
  }
  std::mt19937 rng(3);
  int refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<uint8_t> damaged = bytes;
    for (int k = 0; k < 1 + trial % 5; ++k) damaged[rng() % damaged.size()] = uint8_t(rng());
    auto r = read_maps(damaged.data(), damaged.size(), description->header, description->adjacency);
    if (r.ok()) {
      // Whatever it decodes to is a map the layout can be built from.
      REQUIRE(r->labels.size() == 3);
      REQUIRE(r->block_top_plane.size() == make_stream_layout(description->header.num_vertices, *r).blocks.size());
    } else {
      ++refused;
      CHECK((r.status().code() == ErrorCode::kCorrupt || r.status().code() == ErrorCode::kLimit));
    }
  }
  CHECK(refused > 200);
}
