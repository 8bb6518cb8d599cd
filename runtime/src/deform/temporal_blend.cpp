// Temporal coherence: Takahashi et al. 2006, Sec. 7.
//
// Sec. 7.1 (tracking): landmarks carry stable ids (tile.h; route samples are indexed by route
// distance) and every landmark's constraint is scaled by the area weight (select_landmarks.h),
// which is continuous in the camera, so a landmark entering or leaving the area fades in or out
// instead of switching on. Sec. 7.2 (interpolating shapes): the current terrain is replaced by the
// Gaussian-weighted sum of the shapes of 2M + 1 frames, future frames included (the route is
// known). A shape is the original terrain plus a frame's displacement field, and the weights sum
// to one, so the blended shape is the original plus the blended field; the fields are B-spline
// lattices on one knot grid, so blending them is adding their control points (mba.h addScaled).
#include "deform/temporal_blend.h"

#include <algorithm>
#include <cmath>

namespace clearroute::detail {

std::vector<double> gaussianWeights(int m, double sigma, double phase) {
  std::vector<double> w;
  gaussianWeights(m, sigma, phase, w);
  return w;
}

void gaussianWeights(int m, double sigma, double phase, std::vector<double>& w) {
  w.clear();
  if (m < 0 || !(sigma > 0) || !(phase >= 0 && phase < 1)) {
    w.assign({1.0, 0.0});
    return;
  }
  auto g = [&](double x) { return std::exp(-0.5 * x * x / (sigma * sigma)); };
  const double edge = g(m + 1);
  double sum = 0;
  for (int k = -m; k <= m + 1; ++k) {
    w.push_back(std::max(0.0, g(k - phase) - edge));
    sum += w.back();
  }
  for (double& x : w) x /= sum;
}

Result<MbaLattice> blendFields(const MbaLattice& base, std::span<const MbaLattice* const> fields,
                               std::span<const double> weights) {
  Result<MbaLattice> result;
  MbaLattice acc;
  result.errors = blendFields(base, fields, weights, acc);
  if (!result.errors.hasErrors()) result.value = std::move(acc);
  return result;
}

ErrorList blendFields(const MbaLattice& base, std::span<const MbaLattice* const> fields, std::span<const double> weights,
                      MbaLattice& acc) {
  ErrorList errors;
  if (fields.size() != weights.size()) {
    errors.addError("deform: blendFields needs one weight per field");
    return errors;
  }
  double sum = 0;
  for (std::size_t k = 0; k < fields.size(); ++k)
    if (fields[k] != nullptr) sum += weights[k];
  if (!(sum > 0)) {
    errors.addError("deform: blendFields has no field with weight");
    return errors;
  }
  acc.x0 = base.x0, acc.y0 = base.y0, acc.spacing = base.spacing;
  acc.cellsX = base.cellsX, acc.cellsY = base.cellsY, acc.channels = base.channels;
  acc.control.assign(base.control.size(), 0.0);
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (fields[k] == nullptr) continue;
    const ErrorList e = addScaled(acc, *fields[k], weights[k] / sum);
    if (e.hasErrors()) {
      errors.addError("deform: cannot blend frame fields: " + e.joinedErrors());
      return errors;
    }
  }
  return errors;
}

}  // namespace clearroute::detail
