#include "server/catalog.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "codec/input.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/atomic_file.h"
#include "common/timer.h"

namespace mocast::server {

StatusOr<std::unique_ptr<CatalogItem>> CatalogItem::make(std::string name, std::vector<uint8_t> file) {
  auto item = std::unique_ptr<CatalogItem>(new CatalogItem());
  item->name_ = std::move(name);
  item->file_ = std::move(file);
  const std::vector<uint8_t>& f = item->file_;
  // describe_stream checks the index, the base sections' CRCs and that META, MAPS and RDTB
  // agree; the filter then checks every chunk's CRC and lane table: a damaged file is refused
  // before anyone is served.
  MOCAST_ASSIGN_OR_RETURN(StreamDescription description, describe_stream(f.data(), f.size()));
  if (description.index.file_bytes > f.size()) {
    return make_error(ErrorCode::kTruncated, "file has " + std::to_string(f.size()) + " bytes, its index says " +
                                                 std::to_string(description.index.file_bytes));
  }
  MOCAST_ASSIGN_OR_RETURN(item->filter_, ChunkFilter::build(f, description));
  item->index_ = std::move(description.index);
  item->header_ = std::move(description.header);
  item->rd_table_ = std::move(description.rd_table);
  return item;
}

std::shared_ptr<const std::vector<uint8_t>> CatalogItem::chunk_payload(uint32_t chunk, const FrameSkip& skip) const {
  const auto key = spacing_key(skip);
  {
    std::lock_guard lock(cache_mutex_);
    auto& slots = cache_[key];
    if (slots.empty()) slots.resize(chunk_count());
    if (slots[chunk]) return slots[chunk];
  }
  // Built outside the lock: two sessions may build the same payload once, which is harmless.
  auto payload = std::make_shared<const std::vector<uint8_t>>(filter_.payload(file_, chunk, skip));
  std::lock_guard lock(cache_mutex_);
  auto& slot = cache_[key][chunk];
  if (!slot) slot = payload;
  return slot;
}

std::shared_ptr<const std::vector<float>> CatalogItem::ready_kg_table(const FrameSkip& skip) const {
  if (!skip.active()) return kg_table(skip);  // the RDTB column: no decoding
  std::lock_guard lock(cache_mutex_);
  auto it = kg_tables_.find(spacing_key(skip));
  return it == kg_tables_.end() ? nullptr : it->second;
}

std::shared_ptr<const std::vector<float>> CatalogItem::kg_table(const FrameSkip& skip) const {
  const auto key = spacing_key(skip);
  {
    std::lock_guard lock(cache_mutex_);
    if (auto it = kg_tables_.find(key); it != kg_tables_.end()) return it->second;
  }
  // Built outside the lock, like the payloads.
  std::vector<float> table;
  StatusOr<std::vector<float>> measured = frame_skip_kg_table(file_, skip);
  if (measured.ok()) {
    table = std::move(measured).value();
  } else {
    // The file passed its checks at load, so this is not expected; the file's own column is
    // then the best there is (a lower bound for a skipping session).
    for (const RdEntry& r : rd_table_) table.push_back(r.kg_error);
  }
  auto shared = std::make_shared<const std::vector<float>>(std::move(table));
  std::lock_guard lock(cache_mutex_);
  auto& slot = kg_tables_[key];
  if (!slot) slot = shared;
  return slot;
}

uint64_t CatalogItem::chunk_payload_size(uint32_t chunk, const FrameSkip& skip) const {
  return filter_.payload_size(chunk, skip);
}

wire::CatalogEntry CatalogItem::entry() const {
  wire::CatalogEntry e;
  e.set_name(name_);
  e.set_num_vertices(header_.num_vertices);
  e.set_num_frames(header_.num_frames);
  e.set_num_triangles(header_.num_triangles);
  e.set_frame_rate(header_.frame_rate);
  e.set_bytes(file_.size());
  e.set_chunk_count(chunk_count());
  e.set_base_bytes(base_bytes());
  for (const RdEntry& r : rd_table_) {
    wire::RdPoint* p = e.add_rd_table();
    p->set_end_byte(r.end_byte);
    p->set_significant_fraction(r.significant_fraction);
    p->set_kg_error(r.kg_error);
  }
  return e;
}

std::string Catalog::add(std::unique_ptr<CatalogItem> item) {
  std::string base = item->name();
  std::string name = base;
  for (int n = 2; find(name); ++n) name = base + "-" + std::to_string(n);
  item->name_ = name;
  items_.push_back(std::move(item));
  return name;
}

const CatalogItem* Catalog::find(const std::string& name) const {
  for (const auto& item : items_) {
    if (item->name() == name) return item.get();
  }
  return nullptr;
}

std::string Catalog::names() const {
  std::string out;
  for (const auto& item : items_) out += (out.empty() ? "" : ", ") + item->name();
  return out;
}

std::string catalog_name(const std::string& path) {
  if (is_sample_path(path)) return "sample";
  std::filesystem::path p = std::filesystem::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "pcow/" -> "pcow"
  return p.stem().string();
}

namespace {

Status add_encoded(Catalog& catalog, const std::string& path, const LoadOptions& options) {
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, read_file_bytes(path));
  // The limits of every reader (common/limits.h): a client's decoder would allocate this much.
  MOCAST_RETURN_IF_ERROR(check_stream_size(bytes.data(), bytes.size(), InputLimits{}, path));
  StatusOr<std::unique_ptr<CatalogItem>> item = CatalogItem::make(catalog_name(path), std::move(bytes));
  if (!item.ok()) return item.status().with_context(path);
  const std::string name = catalog.add(std::move(item).value());
  if (options.progress) options.progress("loaded " + path + " as '" + name + "'");
  return {};
}

std::string saved_path(const LoadOptions& options, const std::string& name) {
  return (std::filesystem::path(options.save_dir) / (name + ".mocast")).string();
}

Status add_input(Catalog& catalog, const std::string& path, const LoadOptions& options) {
  const std::string name = catalog_name(path);
  // Checked before the encode, so a long encode does not end in a refusal.
  std::error_code ec;
  if (!options.save_dir.empty() && !options.overwrite && std::filesystem::exists(saved_path(options, name), ec)) {
    return make_error(ErrorCode::kExists, saved_path(options, name) + " exists (--force replaces it)");
  }
  if (options.progress) options.progress("reading " + path);
  StatusOr<Animation> anim = load_animation(path);
  if (!anim.ok()) return anim.status().with_context(path);
  EncodeOptions encode;
  encode.threads = options.threads;
  int last_percent = -1;
  std::string last_stage;
  encode.progress = [&](const std::string& stage, double fraction) {
    // Throttled to whole tens of percent per stage so a long encode prints a few lines only.
    const int percent = int(std::floor(fraction * 10)) * 10;
    if (stage == last_stage && percent == last_percent) return;
    last_stage = stage;
    last_percent = percent;
    if (options.progress) options.progress("encoding " + name + ": " + stage + " " + std::to_string(percent) + "%");
  };
  const Stopwatch clock;
  EncodeReport report;
  StatusOr<std::vector<uint8_t>> bytes = encode_animation(*anim, encode, &report);
  if (!bytes.ok()) return bytes.status().with_context(path);
  if (!options.save_dir.empty()) {
    MOCAST_RETURN_IF_ERROR(
        write_file_atomically(saved_path(options, name), bytes->data(), bytes->size(), options.overwrite));
    if (options.progress) options.progress("saved " + saved_path(options, name));
  }
  StatusOr<std::unique_ptr<CatalogItem>> item = CatalogItem::make(name, std::move(bytes).value());
  if (!item.ok()) return item.status().with_context(path);
  const std::string added = catalog.add(std::move(item).value());
  if (options.progress) {
    const double s = clock.seconds();
    options.progress("encoded " + path + " as '" + added + "': " + std::to_string(report.bytes) + " bytes, " +
                     std::to_string(report.chunks) + " chunks, KG " + std::to_string(report.kg_error) + "%, " +
                     std::to_string(s) + " s");
  }
  return {};
}

}  // namespace

StatusOr<Catalog> load_catalog(const std::vector<std::string>& inputs, const LoadOptions& options) {
  namespace fs = std::filesystem;
  Catalog catalog;
  std::vector<std::string> paths = inputs;
  if (paths.empty()) paths.push_back("sample:");
  for (const std::string& path : paths) {
    std::error_code ec;
    if (is_sample_path(path)) {
      MOCAST_RETURN_IF_ERROR(add_input(catalog, path, options));
    } else if (fs::is_directory(path, ec)) {
      // A folder of encoded files is a catalog folder; any other folder is an OBJ sequence.
      std::set<std::string> encoded;
      for (const auto& e : fs::directory_iterator(path, ec)) {
        if (e.is_regular_file(ec) && e.path().extension() == ".mocast") encoded.insert(e.path().string());
      }
      if (encoded.empty()) {
        MOCAST_RETURN_IF_ERROR(add_input(catalog, path, options));
      } else {
        for (const std::string& file : encoded) MOCAST_RETURN_IF_ERROR(add_encoded(catalog, file, options));
      }
    } else if (!fs::exists(path, ec)) {
      return make_error(ErrorCode::kIo, "no such file or folder: " + path);
    } else if (is_mocast_file(path)) {
      MOCAST_RETURN_IF_ERROR(add_encoded(catalog, path, options));
    } else {
      MOCAST_RETURN_IF_ERROR(add_input(catalog, path, options));
    }
  }
  return catalog;
}

}  // namespace mocast::server
