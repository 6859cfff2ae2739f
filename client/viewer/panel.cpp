#include "client/viewer/panel.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include <imgui.h>

namespace mocast::viewer {

namespace {

std::string human_bytes(uint64_t b) {
  char buf[64];
  if (b < 10000) std::snprintf(buf, sizeof buf, "%llu B", (unsigned long long)b);
  else if (b < 10000000) std::snprintf(buf, sizeof buf, "%.1f kB", double(b) / 1e3);
  else std::snprintf(buf, sizeof buf, "%.2f MB", double(b) / 1e6);
  return buf;
}

}  // namespace

void draw_panel(ViewerApp& app, PanelState& ui) {
  const AppStats& s = app.stats();
  if (!ui.initialised) {
    ui.initialised = true;
    ui.target_kg = float(app.settings().target_kg);
    ui.bandwidth_mbps = float(double(app.settings().bandwidth_bps) / 1e6);
    ui.k1 = int(app.settings().k1);
    ui.k2 = int(app.settings().k2);
  }
  ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowBgAlpha(0.85f);
  ImGui::Begin("mocast", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
  ImGui::TextUnformatted(s.source.c_str());
  if (const auto& snap = app.snapshot()) {
    ImGui::Text("%s: %u vertices, %u triangles", snap->name.c_str(), s.num_vertices, s.num_triangles);
    ImGui::Text("%u frames at %.1f fps", s.num_frames, s.frame_rate);
  }
  ImGui::Text("state: %s", s.state.c_str());
  if (!s.error.empty()) ImGui::TextColored(ImVec4(1, 0.45f, 0.4f, 1), "%s", s.error.c_str());
  ImGui::Separator();

  ImGui::Text("bytes received  %s", human_bytes(s.bytes_received).c_str());
  ImGui::Text("bpvf so far     %.3f", s.bpvf);
  if (s.have_kg) ImGui::Text("KG error (stream) %.4f %%", s.kg_reported);
  else ImGui::TextUnformatted("KG error (stream) -");
  if (s.chunk_count > 0) {
    ImGui::Text("chunks          %u / %u (%u shown)", s.chunks_received, s.chunk_count, s.chunks_decoded);
    ImGui::ProgressBar(float(s.chunks_decoded) / float(s.chunk_count), ImVec2(-1, 0));
  } else {
    ImGui::Text("chunks          %u / ?", s.chunks_received);
  }
  ImGui::Text("bandwidth       %.2f Mbit/s", s.bandwidth_bps / 1e6);
  ImGui::Text("decoder         %s%s", s.decoding ? "working" : "idle",
              s.frames_to_upload ? (", uploading " + std::to_string(s.frames_to_upload) + " frames").c_str() : "");
  if (s.basis_s > 0) ImGui::Text("basis %.2f s, SPIHT %.2f s, inverse GFT %.3f s", s.basis_s, s.spiht_s, s.reconstruct_s);
  ImGui::Separator();

  // Stream control: the server (or the file's simulated link) applies these.
  if (ImGui::Button("Stop here")) app.stop_stream();
  ImGui::SameLine();
  if (ImGui::Button("Continue")) app.continue_stream();
  ImGui::SetNextItemWidth(110);
  ImGui::InputFloat("##kg", &ui.target_kg, 0.0f, 0.0f, "%.3f");
  ImGui::SameLine();
  if (ImGui::Button("set quality target (KG %)")) app.set_target_kg(std::max(0.0f, ui.target_kg));
  ImGui::SetNextItemWidth(110);
  ImGui::InputFloat("##bw", &ui.bandwidth_mbps, 0.0f, 0.0f, "%.2f");
  ImGui::SameLine();
  if (ImGui::Button("set bandwidth cap (Mbit/s)")) {
    app.set_bandwidth(uint64_t(std::max(0.0f, ui.bandwidth_mbps) * 1e6));
  }
  ImGui::SetNextItemWidth(70);
  ImGui::InputInt("k1", &ui.k1);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(70);
  ImGui::InputInt("k2", &ui.k2);
  ui.k1 = std::clamp(ui.k1, 1, 64);
  ui.k2 = std::clamp(ui.k2, 1, 64);
  ImGui::SameLine();
  if (ImGui::Button("apply")) app.set_frame_skip(uint32_t(ui.k1), uint32_t(ui.k2));
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Frame skipping of gentle (k1) and steady (k2) segments: restarts from the base packet");
  ImGui::Separator();

  int mode = int(app.color_mode());
  ImGui::TextUnformatted("colour");
  ImGui::SameLine();
  ImGui::RadioButton("shaded", &mode, int(ColorMode::kShaded));
  ImGui::SameLine();
  ImGui::RadioButton("segment", &mode, int(ColorMode::kSegment));
  ImGui::SameLine();
  ImGui::RadioButton("motion", &mode, int(ColorMode::kMotionClass));
  app.set_color_mode(ColorMode(mode));
  if (app.color_mode() == ColorMode::kMotionClass) {
    ImGui::TextColored(ImVec4(0.90f, 0.30f, 0.25f, 1), "drastic");
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(0.95f, 0.75f, 0.30f, 1), "gentle");
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(0.35f, 0.55f, 0.85f, 1), "steady");
  }
  bool paused = app.paused();
  if (ImGui::Checkbox("paused", &paused)) app.set_paused(paused);
  ImGui::SameLine();
  ImGui::Text("frame %u / %u", s.frame + 1, std::max(1u, s.num_frames));
  if (ImGui::CollapsingHeader("keys and mouse")) {
    ImGui::TextDisabled("space pause, left/right step (shift: 10)");
    ImGui::TextDisabled("C colouring, F follow the mesh, R reset view");
    ImGui::TextDisabled("left drag orbit, right/middle drag pan");
    ImGui::TextDisabled("wheel zoom, Esc quit");
  }
  ImGui::End();
}

}  // namespace mocast::viewer
