// The Dear ImGui panel: what the stream has delivered and the controls a person uses to steer
// it. Reads ViewerApp's stats and turns edits into ViewerApp commands; owns only the values
// being edited (so typing a number does not act before "apply").
#pragma once

#include "client/viewer/viewer_app.h"

namespace mocast::viewer {

struct PanelState {
  bool initialised = false;
  float target_kg = 0;       // percent; 0 = none
  float bandwidth_mbps = 0;  // Mbit/s; 0 = no cap
  int k1 = 1, k2 = 1;
};

// Draws the panel for this frame (between ImGui::NewFrame and ImGui::Render).
void draw_panel(ViewerApp& app, PanelState& state);

}  // namespace mocast::viewer
