// What a server serves: encoded sequences in memory, each with its chunk filter and a cache of
// filtered chunks per (k1, k2).
//
// Thread safety: a Catalog is built once, then only read; CatalogItem::chunk_payload may be
// called from any thread (the cache has its own lock).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "codec/chunk_filter.h"
#include "codec/container.h"
#include "codec/stream_header.h"
#include "common/status.h"
#include "proto/mocast.pb.h"

namespace mocast::server {

class CatalogItem {
 public:
  // Checks the container (describe_stream: index, base sections, META/MAPS/RDTB) and builds
  // the chunk filter (chunk CRCs and lane tables; no decoding).
  static StatusOr<std::unique_ptr<CatalogItem>> make(std::string name, std::vector<uint8_t> file);

  const std::string& name() const { return name_; }
  const std::vector<uint8_t>& file() const { return file_; }
  const StreamHeader& header() const { return header_; }
  const ContainerIndex& index() const { return index_; }
  const std::vector<RdEntry>& rd_table() const { return rd_table_; }
  uint32_t chunk_count() const { return uint32_t(index_.chunk_sections.size()); }
  uint64_t base_bytes() const { return index_.base_end; }

  // Payload of refinement chunk `chunk` (1 <= chunk < chunk_count()) for frame skipping
  // `skip` (ChunkFilter::payload). Filtered payloads are built once per spacing pair and kept.
  std::shared_ptr<const std::vector<uint8_t>> chunk_payload(uint32_t chunk, const FrameSkip& skip) const;
  uint64_t chunk_payload_size(uint32_t chunk, const FrameSkip& skip) const;
  // The KG error after each chunk for a session with `skip` (frame_skip_kg_table; the RDTB
  // column without skipping): what the server reports and stops at. Computed once per
  // spacing pair, on first use (one SPIHT decode of the file), and kept.
  std::shared_ptr<const std::vector<float>> kg_table(const FrameSkip& skip) const;
  // The same when it is at hand without decoding (computed before, or no active skipping),
  // else null: an I/O thread asks this and leaves the decode to kg_table() on a worker.
  std::shared_ptr<const std::vector<float>> ready_kg_table(const FrameSkip& skip) const;

  // Caches are keyed by the spacings served, not by the k a client sent: at most 8 x 8 keys,
  // however many different k1/k2 clients ask for.
  static std::pair<uint32_t, uint32_t> spacing_key(const FrameSkip& skip) {
    return {temporal_spacing(skip.k1), temporal_spacing(skip.k2)};
  }

  // The catalog entry sent to clients.
  wire::CatalogEntry entry() const;

 private:
  friend class Catalog;  // renames on a name clash
  std::string name_;
  std::vector<uint8_t> file_;
  StreamHeader header_;
  ContainerIndex index_;
  std::vector<RdEntry> rd_table_;
  ChunkFilter filter_;
  mutable std::mutex cache_mutex_;
  mutable std::map<std::pair<uint32_t, uint32_t>, std::vector<std::shared_ptr<const std::vector<uint8_t>>>> cache_;
  mutable std::map<std::pair<uint32_t, uint32_t>, std::shared_ptr<const std::vector<float>>> kg_tables_;
};

class Catalog {
 public:
  // Adds an item; a name already taken gets a "-2", "-3"... suffix (returned).
  std::string add(std::unique_ptr<CatalogItem> item);
  const CatalogItem* find(const std::string& name) const;
  const std::vector<std::unique_ptr<CatalogItem>>& items() const { return items_; }
  std::string names() const;  // "a, b, c" for messages

 private:
  std::vector<std::unique_ptr<CatalogItem>> items_;
};

struct LoadOptions {
  int threads = 0;  // encoder threads (for inputs encoded at start-up)
  // When set, each input encoded at start is also written there as <name>.mocast, so the next
  // start can serve the file without encoding again.
  std::string save_dir;
  // Replace an existing <name>.mocast there (kExists otherwise, before encoding).
  bool overwrite = false;
  // Called with a line of progress ("encoding pcow: gft 40%") for the operator.
  std::function<void(const std::string&)> progress;
};

// Builds a catalog from command-line inputs: .mocast files, folders holding .mocast files (all
// of them are served), animation inputs of any format read_animation takes (an OBJ folder, .md2,
// .pc2, ...), or "sample:" (encoded at start with default EncodeOptions). No inputs at all
// serve the built-in sample. Catalog name: the file or folder name without its extension
// ("sample" for the sample).
StatusOr<Catalog> load_catalog(const std::vector<std::string>& inputs, const LoadOptions& options = {});

// Catalog name of an input path.
std::string catalog_name(const std::string& path);

}  // namespace mocast::server
