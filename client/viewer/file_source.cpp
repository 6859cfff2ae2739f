#include "client/viewer/file_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "codec/decoder.h"
#include "common/limits.h"
#include "common/timer.h"

namespace mocast::viewer {

StatusOr<std::unique_ptr<FileSource>> FileSource::open(std::vector<uint8_t> file, std::string label,
                                                       const SourceSettings& settings, Clock clock) {
  std::unique_ptr<FileSource> s(new FileSource());
  s->label_ = std::move(label);
  // The base packet is the one part a viewer cannot do without (describe_stream refuses a file
  // that ends inside it); a file cut inside a refinement chunk is still a valid, coarser stream.
  StatusOr<StreamDescription> description = describe_stream(file.data(), file.size());
  if (!description.ok()) return description.status().with_context(s->label_);
  // The limits of every reader (common/limits.h), before the decoder allocates the positions.
  MOCAST_RETURN_IF_ERROR(check_animation_size(description->header.num_vertices, description->header.num_frames,
                                              InputLimits{}, s->label_));
  s->index_ = std::move(description->index);
  s->header_ = std::move(description->header);
  s->rd_ = std::move(description->rd_table);
  s->file_ = std::move(file);
  s->settings_ = settings;
  s->clock_ = clock ? std::move(clock) : Clock(steady_seconds);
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

void FileSource::set_link(bool drain) {
  const double now = clock_();
  // The burst is the whole file: within a run the link banks what it carried, as a real link
  // whose receiver reads the bytes as they come.
  link_.set_rate(double(settings_.bandwidth_bps) / 8.0, double(std::max<size_t>(file_.size(), 1)), now);
  if (drain) link_.drain(now);
}

void FileSource::end_run(StreamEnd end) {
  committed_ = false;
  end_pending_ = true;
  switch (end) {
    case StreamEnd::kComplete:
      end_message_ = payload_count() == header_.chunk_count ? "complete" : "complete (the file is cut short)";
      break;
    case StreamEnd::kQualityReached: end_message_ = "quality reached"; break;
    case StreamEnd::kBudgetReached: end_message_ = "byte budget reached"; break;
    case StreamEnd::kStopped: end_message_ = "stopped by the viewer"; break;
    case StreamEnd::kNone: break;
  }
}

std::vector<SourceEvent> FileSource::poll() {
  std::vector<SourceEvent> events;
  if (!polled_) {
    // The link opens when the viewer starts asking, not when the file was read: a window
    // that takes a moment to appear must not find half the file already "arrived".
    polled_ = true;
    link_.drain(clock_());
  }
  if (filter_needed() && !skipping_ready() && !filter_error_) {
    if (skipping_job_.valid() && skipping_job_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      StatusOr<SkipPreparation> built = skipping_job_.get();
      if (built.ok()) {
        skipping_ = std::make_shared<const SkipPreparation>(std::move(built).value());
        if (skipping_ready()) run_.set_kg_after(skipping_->kg_after);
      } else {
        filter_error_ = built.status();
      }
    }
    if (!skipping_ready() && !filter_error_ && !skipping_job_.valid()) start_skipping_job();  // k1/k2 changed meanwhile
    if (!skipping_ready() && !filter_error_) {
      link_.drain(clock_());  // the link waits for the filter like a server preparing it
      return events;
    }
  }
  if (filter_error_) {
    if (run_.active()) {
      run_ = StreamRun();
      SourceEvent e;
      e.kind = SourceEvent::Kind::kError;
      e.fatal = true;
      e.message = "frame skipping: " + filter_error_->to_string();
      events.push_back(std::move(e));
    }
    return events;
  }

  const double now = clock_();
  const auto size_of = [this](uint32_t i) { return payload_size(i); };
  while (run_.active()) {
    if (!committed_) {
      // Unlimited: one payload per poll, as fast as the viewer asks, so "stop here" (and the
      // chunk limit of screenshots) still lands between chunks.
      if (settings_.bandwidth_bps == 0 && !events.empty()) break;
      if (const StreamEnd end = run_.next(size_of); end != StreamEnd::kNone) {
        end_run(end);
        break;
      }
      committed_ = true;
    }
    const uint32_t i = run_.next_chunk();
    const uint64_t size = payload_size(i);
    if (settings_.bandwidth_bps > 0) {
      if (link_.tokens(now) < double(size)) break;
      link_.take(double(size), now);
    }
    SourceEvent e;
    e.kind = i == 0 ? SourceEvent::Kind::kBase : SourceEvent::Kind::kChunk;
    e.chunk_index = i;
    e.payload = payload(i);
    e.kg_after = run_.kg_after(i);
    delivered_bytes_ += size;
    run_.sent(size);
    committed_ = false;
    events.push_back(std::move(e));
  }
  if (end_pending_) {
    SourceEvent e;
    e.kind = SourceEvent::Kind::kEnd;
    e.message = end_message_;
    e.complete = run_.next_chunk() >= payload_count();
    events.push_back(std::move(e));
    end_pending_ = false;
  }
  return events;
}

uint64_t FileSource::bytes_received() const {
  uint64_t in_flight = 0;
  if (committed_ && settings_.bandwidth_bps > 0) {
    const double carried = link_.tokens(clock_());
    in_flight = uint64_t(std::min(std::max(carried, 0.0), double(payload_size(run_.next_chunk()))));
  }
  return delivered_bytes_ + in_flight;
}

void FileSource::stop() { run_.request_stop(); }

void FileSource::resume() {
  run_.cancel_stop();
  if (run_.active() || run_.next_chunk() >= payload_count()) return;
  run_.continue_run();
  link_.drain(clock_());
}

void FileSource::update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) {
  if (target_kg) settings_.target_kg = run_.limits().target_kg = std::max(0.0, *target_kg);
  if (bandwidth_bps) {
    settings_.bandwidth_bps = *bandwidth_bps;
    set_link(false);  // bytes carried so far count at the old rate
  }
}

void FileSource::restart(uint32_t k1, uint32_t k2) {
  settings_.k1 = std::max(1u, k1);
  settings_.k2 = std::max(1u, k2);
  run_ = StreamRun(payload_count(), StreamLimits{settings_.target_kg, 0}, 0);
  if (!filter_needed()) {
    std::vector<float> kg;
    for (const RdEntry& r : rd_) kg.push_back(r.kg_error);
    run_.set_kg_after(std::move(kg));
  } else if (skipping_ready()) {
    run_.set_kg_after(skipping_->kg_after);
  }
  committed_ = false;
  end_pending_ = false;
  set_link(true);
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
