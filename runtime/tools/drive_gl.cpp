// clearroute-drive's GL path (drive_gl.h).
#include "drive_gl.h"

#include <algorithm>
#include <utility>

namespace clearroute::tools {

GlScene driveGlScene(std::span<const GlMesh> meshes, std::span<const RenderLine> lines, const Enu& car,
                     double headingRad) {
  const std::size_t placed = std::min<std::size_t>(2, lines.size());
  GlScene scene;
  scene.meshes = meshes;
  scene.lines = lines.first(lines.size() - placed);
  scene.placedLines = lines.last(placed);
  scene.car = car;
  scene.carHeadingRad = headingRad;
  return scene;
}

#if CLEARROUTE_HAVE_GL

struct DriveGl::State {
  std::unique_ptr<GlRenderer> gl;
  std::vector<GlMesh> meshes, distantMeshes;  // reused from view to view
};

DriveGl::DriveGl(std::unique_ptr<State> state) : state_(std::move(state)) {}
DriveGl::~DriveGl() = default;

Result<std::unique_ptr<DriveGl>> DriveGl::open() {
  auto made = GlRenderer::create();
  if (!made.ok()) {
    Result<std::unique_ptr<DriveGl>> r;
    r.errors = made.errors;
    return r;
  }
  auto state = std::make_unique<State>();
  state->gl = std::move(*made.value);
  return {std::unique_ptr<DriveGl>(new DriveGl(std::move(state))), {}};
}

std::string DriveGl::deviceLine() const {
  const GlDeviceInfo& d = state_->gl->device();
  return d.renderer + "; " + d.version + "; EGL " + d.platform + "; " + (d.software ? "software" : "hardware");
}

ErrorList DriveGl::draw(const CameraView& camera, const DriveGlMeshes& near, const DriveGlMeshes& distant,
                        const CameraView* distantCamera, std::span<const RenderLine> lines, const Enu& car,
                        double headingRad, const ShadingOptions& shading, const ViewDeformation* field,
                        FrameBuffers& out) {
  auto glMeshes = [](const DriveGlMeshes& layer, std::vector<GlMesh>& into) {
    into.clear();
    for (std::size_t k = 0; k < layer.keys.size() && k < layer.meshes.size(); ++k)
      into.push_back({layer.keys[k], layer.meshes[k]});
  };
  glMeshes(near, state_->meshes);
  glMeshes(distant, state_->distantMeshes);
  GlScene scene = driveGlScene(state_->meshes, lines, car, headingRad);
  scene.distantMeshes = state_->distantMeshes;
  scene.distantCamera = distantCamera;
  return state_->gl->draw(camera, scene, shading, field, out);
}

#else  // built without the GL renderer (CLEARROUTE_BUILD_GL=OFF)

struct DriveGl::State {};

DriveGl::DriveGl(std::unique_ptr<State> state) : state_(std::move(state)) {}
DriveGl::~DriveGl() = default;

Result<std::unique_ptr<DriveGl>> DriveGl::open() {
  return Result<std::unique_ptr<DriveGl>>::failure(
      "this build has no GL renderer (configured with CLEARROUTE_BUILD_GL=OFF)");
}

std::string DriveGl::deviceLine() const {
  return {};
}

ErrorList DriveGl::draw(const CameraView&, const DriveGlMeshes&, const DriveGlMeshes&, const CameraView*,
                        std::span<const RenderLine>, const Enu&, double, const ShadingOptions&, const ViewDeformation*,
                        FrameBuffers&) {
  ErrorList e;
  e.addError("this build has no GL renderer");
  return e;
}

#endif

}  // namespace clearroute::tools
