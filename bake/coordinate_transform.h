// An owned OGR/PROJ coordinate transformation. One per thread: a transformation is not
// thread-safe. Shared by every stage that projects coordinates.
#pragma once

#include <ogr_spatialref.h>

#include <memory>

namespace clearroute::bake {

struct TransformDeleter {
  void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

}  // namespace clearroute::bake
