// Rate control: the quantisation step (given, or searched for a target KG or rate), the
// segmentation candidates compared at equal quality, and the decoded-KG check. What one encode
// at a step does is in encoder_model.h (the trajectory model) and stream_writer.h (the stream).
#include "codec/encoder.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <tuple>
#include <utility>
#include <vector>

#include "codec/encoder_model.h"
#include "codec/stream_header.h"
#include "codec/stream_writer.h"
#include "common/metrics.h"
#include "common/timer.h"

namespace mocast {
namespace {

// The quantisation step: given, from a target KG error (the complete stream's error grows with
// the step: bisection in log space) or a target rate (the size falls as the step grows), or
// the default fraction of the bounding-box diagonal. `near_step` (0: none) is the step another
// candidate segmentation needed for the same target: the GFT is orthonormal, so the error of a
// step depends little on the segmentation (another S needs a step within 3 % on cow; another K
// up to 25 % off) and the search starts from a narrow bracket around it, widened until it
// holds the answer, instead of the whole range. Both searches stop at the
// same bracket ratio, so the steps they find differ by at most that ratio from the exact one.
double choose_step(const Transformed& t, const EncodeOptions& options, double diagonal, const Animation& anim,
                   double near_step = 0) {
  if (options.step > 0) return options.step;
  if (options.target_kg <= 0 && options.target_bpvf <= 0) return options.step_fraction * diagonal;
  const double budget_bits = options.target_bpvf * double(anim.num_vertices) * anim.num_frames;
  // True when the step is fine enough for the target: within the KG error, or over the budget
  // (then the answer is coarser). Both hold for every step below a threshold and for none
  // above it, so the steps tried so far bound it: a step at or below one found fine is fine,
  // at or above one found too coarse is not, without quantising again. The searches below
  // find the same step as a plain bisection; this memory only lets a first bracket (below)
  // spare them the tries far from the answer, which are the expensive ones (a fine step keeps
  // hundreds of modes of every group).
  double known_fine = 0, known_coarse = std::numeric_limits<double>::infinity();
  // Every try's log step and log KG, for the secant below.
  struct Try {
    double log_step, log_kg;
  };
  std::vector<Try> tries;
  auto fine_enough = [&](double step) {
    if (step <= known_fine) return true;
    if (step >= known_coarse) return false;
    bool fine;
    if (options.target_kg > 0) {
      const double kg = quantise(t, step, true).kg_error;
      tries.push_back({std::log(step), std::log(std::max(kg, 1e-300))});
      fine = kg <= options.target_kg;
    } else {
      fine = double(code_at(anim, t, options, step).bits()) > budget_bits;
    }
    (fine ? known_fine : known_coarse) = step;
    return fine;
  };
  const double floor_step = diagonal * 1e-7, ceiling_step = diagonal * 0.5;
  double lo = floor_step, hi = ceiling_step;
  constexpr double kNearBracket = 1.03;
  const double first_probe = std::clamp(options.step_fraction * diagonal * 4, floor_step, ceiling_step);
  if (options.target_kg > 0) {
    // The bisection below (the first bracket from near_step or from a probe, then halving it
    // to 1 %), without trying its midpoints one by one. When the error grows with the step its
    // answer is the lower end of the one final bracket whose lower end is fine and whose upper
    // end is not (floor_step and ceiling_step count as fine and too coarse untried), so that
    // bracket is guessed from a secant in log-log space through the two tries nearest the
    // target (KG is close to a power of the step there; a slope of 1 from one try, near_step
    // itself from none), then its ends are tried, moving one bracket at a time while they say
    // the answer is beyond, and widening the first bracket as the bisection would when the
    // answer is outside it. The same step in 3 tries for cow's first candidate and 2 for the
    // others, where the bisection took 11 and 5-6.
    if (near_step > 0) {
      lo = std::max(floor_step, near_step / kNearBracket);
      hi = std::min(ceiling_step, near_step * kNearBracket);
      // The principal trajectories down to the floor the bisection's first try (lo) set.
      prepare_modes(t, lo);
    } else {
      fine_enough(first_probe);  // the bisection's first try, which sets the modes' floor
    }
    // The final bracket the bisection reaches when every midpoint at or below x is fine.
    auto bracket_of = [&](double x) {
      double l = lo, h = hi;
      for (int i = 0; i < 40 && h / l > 1.01; ++i) {
        const double mid = std::sqrt(l * h);
        (mid <= x ? l : h) = mid;
      }
      return std::pair<double, double>(l, h);
    };
    const double log_target = std::log(options.target_kg);
    for (int widen = 0; widen < 1000; ++widen) {
      int beyond = 0;  // -1: the answer is below lo, +1: above hi
      for (int i = 0; i < 1000 && beyond == 0; ++i) {
        // Between the finest step known too coarse and the coarsest known fine: the secant's
        // estimate in log-log space (through the nearest tries on either side of the target,
        // or from the tries on one side), or their middle once it has missed three times.
        const double known_lo = std::max(lo, known_fine), known_hi = std::min(hi, known_coarse);
        double x = near_step > 0 ? near_step : std::sqrt(lo * hi);
        if (i >= 3) {
          x = std::sqrt(known_lo * known_hi);
        } else if (!tries.empty()) {
          const Try* below = nullptr;  // the coarsest fine try
          const Try* above = nullptr;  // the finest coarse one
          const Try* nearest = &tries[0];
          const Try* farthest = &tries[0];
          for (const Try& a : tries) {
            if (a.log_kg <= log_target && (!below || a.log_step > below->log_step)) below = &a;
            if (a.log_kg > log_target && (!above || a.log_step < above->log_step)) above = &a;
            if (std::abs(a.log_kg - log_target) < std::abs(nearest->log_kg - log_target)) nearest = &a;
          }
          for (const Try& a : tries) {
            if (std::abs(a.log_step - nearest->log_step) > std::abs(farthest->log_step - nearest->log_step)) farthest = &a;
          }
          const Try* a = below && above ? below : nearest;
          const Try* b = below && above ? above : farthest;
          // KG grows about as step^0.8 near KG 0.5 % on the bench sequences.
          double slope = 0.8;
          if (a->log_step != b->log_step) {
            const double s = (b->log_kg - a->log_kg) / (b->log_step - a->log_step);
            if (std::isfinite(s) && s > 0.1 && s < 10) slope = s;
          }
          x = std::exp(a->log_step + (log_target - a->log_kg) / slope);
        }
        const auto [l, h] = bracket_of(std::clamp(x, known_lo, known_hi * (1 - 1e-12)));
        // Each pass tries at least one new end: l < known_hi and h > known_lo.
        if (!(l <= floor_step || fine_enough(l))) {
          if (l <= lo) beyond = -1;
        } else if (h < ceiling_step && fine_enough(h)) {
          if (h >= hi) beyond = 1;
        } else {
          return l;
        }
      }
      // The bisection's widening of the first bracket (only a near_step bracket has tried ends).
      if (beyond < 0) {
        hi = lo;
        lo = std::max(floor_step, lo / (kNearBracket * kNearBracket));
        while (lo > floor_step && !fine_enough(lo)) {
          hi = lo;
          lo = std::max(floor_step, lo / (kNearBracket * kNearBracket));
        }
      } else if (beyond > 0) {
        lo = hi;
        hi = std::min(ceiling_step, hi * kNearBracket * kNearBracket);
        while (hi < ceiling_step && fine_enough(hi)) {
          lo = hi;
          hi = std::min(ceiling_step, hi * kNearBracket * kNearBracket);
        }
      } else {
        break;  // no bracket settled in 1000 moves: not reached for a finite error
      }
    }
    return lo;
  }
  if (near_step == 0) {
    // First bracket, within a factor of 2, from the default step (about the error of KG 0.5 %
    // on the bench sequences), coarse steps first: they keep the fewest modes.
    double probe = first_probe;
    if (fine_enough(probe)) {
      while (probe < ceiling_step && fine_enough(probe)) probe = std::min(ceiling_step, probe * 2);
    } else {
      while (probe > floor_step && !fine_enough(probe)) probe = std::max(floor_step, probe / 2);
    }
  }
  if (near_step > 0) {
    lo = std::max(floor_step, near_step / kNearBracket);
    hi = std::min(ceiling_step, near_step * kNearBracket);
    while (lo > floor_step && !fine_enough(lo)) {
      hi = lo;
      lo = std::max(floor_step, lo / (kNearBracket * kNearBracket));
    }
    while (hi < ceiling_step && fine_enough(hi)) {
      lo = hi;
      hi = std::min(ceiling_step, hi * kNearBracket * kNearBracket);
    }
  }
  for (int i = 0; i < 24 && hi / lo > 1.02; ++i) {
    const double mid = std::sqrt(lo * hi);
    (fine_enough(mid) ? lo : hi) = mid;
  }
  return hi;
}

// One segmentation candidate: the analysis segmented with analysis_options (its S), its bases
// and signals, its step searched next to `near_step` (choose_step) and the stream coded there.
// The segmentation is written into prepared.analysis, which transform() reads.
struct Candidate {
  Transformed t;
  double step = 0;
  Coded coded;
  EncodeReport report;              // stage times
  EncodeReport::Candidate summary;  // what the report lists for every candidate tried
};

StatusOr<Candidate> code_candidate(Prepared& prepared, const AnalysisOptions& analysis_options,
                                   const EncodeOptions& options, const Animation& anim, double diagonal,
                                   double near_step) {
  const Stopwatch candidate_start;
  MOCAST_RETURN_IF_ERROR(segment_clusters(prepared.coded, analysis_options, prepared.analysis));
  Candidate candidate;
  candidate.report.analysis_s = candidate_start.seconds();
  transform(prepared, options, candidate.t, candidate.report);
  if (options.progress) options.progress("coding", 0);
  const Stopwatch coding_start;
  candidate.step = choose_step(candidate.t, options, diagonal, anim, near_step);
  candidate.coded = code_at(anim, candidate.t, options, candidate.step);
  candidate.report.coding_s = coding_start.seconds();
  EncodeReport::Candidate& tried = candidate.summary;
  tried.clusters = uint32_t(candidate.t.layout.cluster_frames.size());
  tried.kmeans_segments = uint32_t(prepared.analysis.chosen_segments);
  tried.segments = uint32_t(candidate.t.layout.segments.size());
  tried.step = candidate.step;
  tried.draft_bytes = candidate.coded.draft.file.size();
  tried.kg_error = candidate.coded.q.kg_error;
  tried.seconds = candidate_start.seconds();
  return candidate;
}

// Equal quality. With a target KG every candidate's step meets it (the bisections stop within
// 1 % in step), so the smaller file wins; with a target rate every candidate is within the
// budget, so the lower KG wins. With a given or the default step all candidates are quantised
// with that one step; the GFT is orthonormal, so their errors are then nearly equal, and the
// smaller file wins. A Lagrangian would need a rate-distortion slope to weigh that spread
// against bytes; a user who fixes the step has fixed the distortion and asks for the smallest
// file at it. Ties keep the earlier candidate (false).
bool better_candidate(const Coded& a, const Coded& b, const EncodeOptions& options, bool step_search) {
  if (step_search && options.target_bpvf > 0) return a.q.kg_error < b.q.kg_error;
  return a.bits() < b.bits();
}

}  // namespace

StatusOr<std::vector<uint8_t>> encode_animation(const Animation& anim, const EncodeOptions& options,
                                                EncodeReport* report_out) {
  const Stopwatch start;
  EncodeReport report;
  MOCAST_RETURN_IF_ERROR(validate_status(anim));
  if (options.target_kg > 0 && options.target_bpvf > 0) {
    return make_error(ErrorCode::kUsage, "give at most one of target KG and target bpvf");
  }
  if (!(options.base_fraction > 0 && options.base_fraction <= 1) || !(options.chunk_fraction > 0 && options.chunk_fraction <= 1)) {
    return make_error(ErrorCode::kUsage, "base and chunk fractions must be in (0, 1]");
  }
  if (options.analysis.max_segment_size == 0 || options.analysis.max_segment_size > kMaxSegmentVertices) {
    return make_error(ErrorCode::kUsage, "the segment size bound must be 1.." + std::to_string(kMaxSegmentVertices) +
                                             " (the largest GFT basis a decoder builds)");
  }
  const double diagonal = std::max(bounding_box(anim).diagonal(), 1e-12);

  Prepared prepared;
  MOCAST_RETURN_IF_ERROR(prepare(anim, options, prepared));
  if (options.progress) options.progress("analysis", 0);
  const Stopwatch analysis_start;
  AnalysisOptions analysis_options = options.analysis;
  // Automatic K is one cluster: with per-group temporal bases, splitting the frames splits the
  // trajectories each basis sees and repeats the bases (cow at KG 0.5 %: the analysis'
  // proposal K = 2 codes 51 % larger), so the frame clustering is used only when asked for.
  if (analysis_options.clusters == 0) analysis_options.clusters = 1;
  MOCAST_ASSIGN_OR_RETURN(prepared.analysis, analyze_temporal(prepared.coded, analysis_options));
  const double analysis_s = analysis_start.seconds();

  // Automatic S is chosen by rate-distortion: candidates are coded at equal quality and the
  // best wins (better_candidate): the rule's S (choose_segments), then the other values of
  // segment_candidates. Features, connectivity and the frame clustering are computed once;
  // each candidate reruns only the segmentation, the bases, the transform and a step search
  // that starts next to the best step so far (choose_step).
  const bool step_search = options.step <= 0 && (options.target_kg > 0 || options.target_bpvf > 0);
  std::vector<int> segment_counts = {options.analysis.segments > 0 ? options.analysis.segments
                                                                   : choose_segments(anim.num_vertices)};
  if (options.analysis.segments == 0) {
    for (int segments : segment_candidates(anim.num_vertices)) {
      if (segments != segment_counts[0]) segment_counts.push_back(segments);
    }
  }
  std::optional<Candidate> best;
  for (int segments : segment_counts) {
    analysis_options.segments = segments;
    MOCAST_ASSIGN_OR_RETURN(Candidate candidate, code_candidate(prepared, analysis_options, options, anim, diagonal,
                                                                best ? best->step : 0));
    report.candidates.push_back(candidate.summary);
    if (!best || better_candidate(candidate.coded, best->coded, options, step_search)) {
      best = std::move(candidate);
      report.chosen_candidate = uint32_t(report.candidates.size() - 1);
    }
  }
  // The size is not monotone in the step at this scale (a mode crossing the floor or the
  // pruning slope moves it by a few tenths of a percent either way: samba's stream grows by
  // 0.25 % from step 0.02775 to 0.02783), so two finer steps within the bisection's bracket,
  // both within the target, are coded too and the smallest file kept.
  if (step_search && options.target_kg > 0) {
    const double searched = best->step;
    for (const double finer : {1.0033, 1.0066}) {
      const double step = searched / finer;
      Coded other = code_at(anim, best->t, options, step);
      if (other.q.kg_error <= options.target_kg && other.bits() < best->coded.bits()) {
        best->coded = std::move(other);
        best->step = step;
      }
    }
  }
  report.analysis_s = analysis_s + best->report.analysis_s;
  report.basis_s = best->report.basis_s;
  report.coding_s = best->report.coding_s;
  report.search_s = analysis_start.seconds();
  Transformed t = std::move(best->t);
  t.coded = std::move(prepared.coded);
  t.analysis.features = std::move(prepared.analysis.features);
  double step = best->step;
  Coded coded = std::move(best->coded);
  report.kmeans_segments = report.candidates[report.chosen_candidate].kmeans_segments;
  const Quantised& q = coded.q;
  const EmbeddedStream& e = coded.e;
  const std::vector<size_t>& cuts = coded.cuts;

  const Stopwatch rd_start;
  const Animation& reference = options.store_vertex_order ? anim : t.coded;
  MOCAST_ASSIGN_OR_RETURN(std::vector<RdEntry> rd, measure_rd(reference, coded.draft.file, e, cuts, q.nonzero, options));
  // The step search works with quantise()'s error, which the decoder's single-precision
  // synthesis can exceed in the fourth digit: a target KG is a promise about the decoded
  // stream, so step down until the decode keeps it (rarely more than once).
  for (int retry = 0; retry < 8 && options.target_kg > 0 && rd.back().kg_error > options.target_kg; ++retry) {
    step *= 0.998 * options.target_kg / rd.back().kg_error;
    coded = code_at(anim, t, options, step);
    MOCAST_ASSIGN_OR_RETURN(rd, measure_rd(reference, coded.draft.file, e, cuts, q.nonzero, options));
  }
  Assembled final_file = assemble(anim, options, t, q, coded.chunks, step, rd, report);
  report.rd_s = rd_start.seconds();

  report.bytes = final_file.file.size();
  report.bpvf = bits_per_vertex_frame(report.bytes, anim.num_vertices, anim.num_frames);
  report.kg_error = rd.back().kg_error;
  report.step = step;
  report.clusters = uint32_t(t.layout.cluster_frames.size());
  report.segments = uint32_t(t.layout.segments.size());
  report.chunks = uint32_t(cuts.size());
  report.base_bytes = final_file.base_bytes;
  report.connectivity_bits_per_triangle =
      anim.num_triangles() ? 8.0 * double(report.connectivity_bytes) / double(anim.num_triangles()) : 0;
  report.total_s = start.seconds();
  if (report_out) *report_out = report;
  return std::move(final_file.file);
}

}  // namespace mocast
