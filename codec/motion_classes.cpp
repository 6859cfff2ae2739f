// Motion classes of segment groups (§7 of the analysis): drastic, gentle or steady by their
// mean motion strength. Contracts are in analysis.h.
#include <algorithm>
#include <vector>

#include "codec/analysis.h"
#include "codec/analysis_detail.h"

namespace mocast::analysis_detail {

void assign_motion_classes(AnalysisResult& r, const AnalysisOptions& o) {
  std::vector<double> all;
  for (const Cluster& c : r.clusters)
    for (const SegmentGroup& g : c.groups) all.push_back(g.mean_strength);
  std::sort(all.begin(), all.end());
  double steady = 0, drastic = 0;
  if (!all.empty()) {
    steady = all[all.size() / 3];
    drastic = all[(2 * all.size()) / 3];
  }
  if (o.steady_threshold >= 0) steady = o.steady_threshold;
  if (o.drastic_threshold >= 0) drastic = o.drastic_threshold;
  if (drastic < steady) steady = drastic;
  r.steady_threshold = steady;
  r.drastic_threshold = drastic;
  for (Cluster& c : r.clusters) {
    for (SegmentGroup& g : c.groups) {
      g.motion_class = g.mean_strength >= drastic ? MotionClass::kDrastic
                       : g.mean_strength < steady ? MotionClass::kSteady
                                                  : MotionClass::kGentle;
      for (uint32_t s : g.segments) c.segments[s].motion_class = g.motion_class;
    }
  }
}

}  // namespace mocast::analysis_detail
