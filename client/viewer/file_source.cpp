#include "client/viewer/file_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "codec/decoder.h"

namespace mocast::viewer {

namespace {

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

StatusOr<std::unique_ptr<FileSource>> FileSource::open(std::vector<uint8_t> file, std::string label,
                                                       const SourceSettings& settings, Clock clock) {
  std::unique_ptr<FileSource> s(new FileSource());
  s->label_ = std::move(label);
  // The base packet is the one part a viewer cannot do without (describe_stream refuses a file
  // that ends inside it); a file cut inside a refinement chunk is still a valid, coarser stream.
  StatusOr<StreamDescription> description = describe_stream(file.data(), file.size());
  if (!description.ok()) return description.status().with_context(s->label_);
  s->index_ = std::move(description->index);
  s->header_ = std::move(description->header);
  s->rd_ = std::move(description->rd_table);
  s->file_ = std::move(file);
  s->settings_ = settings;
  s->clock_ = clock ? std::move(clock) : Clock(steady_seconds);
  s->last_time_ = s->clock_();
  s->restart(std::max(1u, settings.k1), std::max(1u, settings.k2));
  return s;
}

FileSource::~FileSource() = default;  // the future's destructor waits for a running filter build

uint32_t FileSource::payload_count() const {
  // Chunks that start inside the bytes we hold; the last one may be cut short.
  uint32_t n = 0;
  for (uint32_t i = 0; i < index_.chunk_sections.size(); ++i) {
    if (index_.sections[index_.chunk_sections[i]].offset < file_.size()) n = i + 1;
  }
  return n;
}

uint64_t FileSource::payload_size(uint32_t i) const {
  if (i == 0) return index_.base_end;
  if (filter_needed() && skipping_ready() && index_.file_bytes <= file_.size()) {
    return skipping_->filter.payload_size(i, skipping_->skip);
  }
  const SectionEntry& e = index_.sections[index_.chunk_sections[i]];
  return std::min<uint64_t>(e.length, file_.size() - e.offset);
}

std::vector<uint8_t> FileSource::payload(uint32_t i) const {
  if (i == 0) return {file_.begin(), file_.begin() + ptrdiff_t(index_.base_end)};
  if (filter_needed() && skipping_ready() && index_.file_bytes <= file_.size()) {
    return skipping_->filter.payload(file_, i, skipping_->skip);
  }
  const SectionEntry& e = index_.sections[index_.chunk_sections[i]];
  const uint64_t end = std::min<uint64_t>(e.offset + e.length, file_.size());
  return {file_.begin() + ptrdiff_t(e.offset), file_.begin() + ptrdiff_t(end)};
}

void FileSource::advance_clock() {
  const double now = clock_();
  if (running_ && settings_.bandwidth_bps > 0 && next_ < payload_count()) {
    credit_bytes_ += std::max(0.0, now - last_time_) * double(settings_.bandwidth_bps) / 8.0;
  }
  last_time_ = now;
}

std::vector<SourceEvent> FileSource::poll() {
  std::vector<SourceEvent> events;
  if (!polled_) {
    // The link opens when the viewer starts asking, not when the file was read: a window
    // that takes a moment to appear must not find half the file already "arrived".
    polled_ = true;
    last_time_ = clock_();
  }
  if (filter_needed() && !skipping_ready() && !filter_error_) {
    if (skipping_job_.valid() && skipping_job_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      StatusOr<SkipPreparation> built = skipping_job_.get();
      if (built.ok()) {
        skipping_ = std::make_shared<const SkipPreparation>(std::move(built).value());
      } else {
        filter_error_ = built.status();
      }
    }
    if (!skipping_ready() && !filter_error_ && !skipping_job_.valid()) start_skipping_job();  // k1/k2 changed meanwhile
    if (!skipping_ready() && !filter_error_) {
      last_time_ = clock_();  // the link waits for the filter like a server preparing it
      return events;
    }
  }
  if (filter_error_) {
    if (running_) {
      running_ = false;
      SourceEvent e;
      e.kind = SourceEvent::Kind::kError;
      e.fatal = true;
      e.message = "frame skipping: " + filter_error_->to_string();
      events.push_back(std::move(e));
    }
    return events;
  }

  advance_clock();
  const uint32_t count = payload_count();
  if (stop_requested_ && credit_bytes_ <= 0) {
    // Nothing in flight: "stop here" takes effect at once.
    stop_requested_ = false;
    running_ = false;
    end_pending_ = true;
    end_message_ = "stopped by the viewer";
  }
  while (running_ && next_ < count) {
    const uint64_t size = payload_size(next_);
    if (settings_.bandwidth_bps > 0) {
      if (credit_bytes_ < double(size)) break;
      credit_bytes_ -= double(size);
    } else if (!events.empty()) {
      // Unlimited: one payload per poll, as fast as the viewer asks, so "stop here" (and the
      // chunk limit of screenshots) still lands between chunks.
      break;
    }
    SourceEvent e;
    e.kind = next_ == 0 ? SourceEvent::Kind::kBase : SourceEvent::Kind::kChunk;
    e.chunk_index = next_;
    e.payload = payload(next_);
    e.kg_after = filter_needed() ? skipping_->kg_after[next_] : rd_[next_].kg_error;
    delivered_bytes_ += size;
    ++next_;
    events.push_back(std::move(e));
    const float kg = events.back().kg_after;
    if (next_ == count) {
      running_ = false;
      end_pending_ = true;
      end_message_ = count == header_.chunk_count ? "complete" : "complete (the file is cut short)";
    } else if (settings_.target_kg > 0 && kg <= settings_.target_kg) {
      running_ = false;
      end_pending_ = true;
      end_message_ = "quality reached";
    } else if (stop_requested_) {
      stop_requested_ = false;
      running_ = false;
      end_pending_ = true;
      end_message_ = "stopped by the viewer";
    }
    if (!running_) credit_bytes_ = 0;
  }
  if (end_pending_) {
    SourceEvent e;
    e.kind = SourceEvent::Kind::kEnd;
    e.message = end_message_;
    e.complete = next_ >= count;
    events.push_back(std::move(e));
    end_pending_ = false;
  }
  return events;
}

uint64_t FileSource::bytes_received() const {
  uint64_t in_flight = 0;
  if (running_ && settings_.bandwidth_bps > 0 && next_ < payload_count()) {
    in_flight = uint64_t(std::min(std::max(credit_bytes_, 0.0), double(payload_size(next_))));
  }
  return delivered_bytes_ + in_flight;
}

void FileSource::stop() {
  if (running_) stop_requested_ = true;
}

void FileSource::resume() {
  stop_requested_ = false;
  if (running_ || next_ >= payload_count()) return;
  running_ = true;
  last_time_ = clock_();
}

void FileSource::update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) {
  advance_clock();  // bytes carried so far count at the old rate
  if (target_kg) settings_.target_kg = std::max(0.0, *target_kg);
  if (bandwidth_bps) settings_.bandwidth_bps = *bandwidth_bps;
}

void FileSource::restart(uint32_t k1, uint32_t k2) {
  settings_.k1 = std::max(1u, k1);
  settings_.k2 = std::max(1u, k2);
  next_ = 0;
  credit_bytes_ = 0;
  running_ = true;
  stop_requested_ = false;
  end_pending_ = false;
  last_time_ = clock_();
  if (filter_needed() && !skipping_ready() && !skipping_job_.valid() && !filter_error_) start_skipping_job();
}

void FileSource::start_skipping_job() {
  // The filter reads and CRC-checks every chunk, the KG table decodes the SPIHT data: off this
  // thread, as a server prepares them.
  const std::vector<uint8_t>* file = &file_;
  const FrameSkip skip{settings_.k1, settings_.k2};
  skipping_job_ = std::async(std::launch::async, [file, skip]() -> StatusOr<SkipPreparation> {
    MOCAST_ASSIGN_OR_RETURN(ChunkFilter filter, ChunkFilter::build(*file));
    MOCAST_ASSIGN_OR_RETURN(std::vector<float> kg_after, frame_skip_kg_table(*file, skip));
    return SkipPreparation{skip, std::move(filter), std::move(kg_after)};
  });
}

std::string FileSource::description() const {
  std::string d = "file " + label_;
  if (filter_needed() && !skipping_ready() && !filter_error_) d += " (preparing frame skipping)";
  return d;
}

}  // namespace mocast::viewer
