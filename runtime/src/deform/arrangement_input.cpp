// clearroute deform: the arrangement's input for a frame (arrangement_input.h; Takahashi et al.
// 2006, Sec. 5.1).
#include "deform/arrangement_input.h"

#include <clearroute/deform.h>

namespace clearroute::detail {

ArrangementInput arrangementInput(const CameraView& camera, const Enu& car, const SelectedLandmarks& selection) {
  ArrangementInput in;
  std::vector<std::int64_t> inputOf(selection.landmarks.size(), -1);
  for (std::size_t i = 0; i < selection.landmarks.size(); ++i) {
    const SelectedLandmark& l = selection.landmarks[i];
    const ScreenPoint p = projectToScreen(camera, l.position);
    const ScreenPoint q = projectToScreen(camera, Enu{l.position.e, l.position.n, car.u});
    if (!p.inFront || !q.inFront || !(eyeDepthM(camera, l.position) > 0)) continue;
    inputOf[i] = static_cast<std::int64_t>(in.landmarks.size());
    in.landmarks.push_back({{p.x, p.y}, {q.x, q.y}, l.road ? LandmarkKind::Road : LandmarkKind::Terrain});
    in.selected.push_back(static_cast<std::uint32_t>(i));
  }
  for (const auto& e : selection.edges)
    if (inputOf[e[0]] >= 0 && inputOf[e[1]] >= 0)
      in.edges.push_back({static_cast<std::uint32_t>(inputOf[e[0]]), static_cast<std::uint32_t>(inputOf[e[1]])});
  return in;
}

std::vector<CdtPoint> arrangementCdtPoints(std::span<const ArrangeLandmark> landmarks) {
  std::vector<CdtPoint> points(landmarks.size());
  for (std::size_t i = 0; i < landmarks.size(); ++i) points[i] = {landmarks[i].q.x, landmarks[i].q.y};
  return points;
}

}  // namespace clearroute::detail
