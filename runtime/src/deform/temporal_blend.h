// clearroute runtime, private to src/deform: the temporal blend of Takahashi et al. 2006, Sec. 7.2
// (temporal_blend.cpp): Gaussian weights over the keyframes around a frame and the blend of their
// B-spline fields (exact: B-splines are linear in their control points and every keyframe's
// lattice lies on one world-aligned knot grid).
// Thread-safety: pure functions.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/result.h>

#include "deform/mba.h"

#include <span>
#include <vector>

namespace clearroute::detail {

/// The temporal weights of Sec. 7.2 for a frame `phase` (in [0, 1)) of the way from one keyframe
/// to the next: weights for the keyframes at offsets k = -M .. M + 1 (size 2M + 2), Gaussian in
/// x = k - phase with sigma keyframes, minus the Gaussian's value at M + 1 so they fall to zero at
/// the window's edges, normalised to sum to one. At phase 0 the last weight is 0: exactly the
/// paper's 2M + 1 frames. The taper makes the blended shape continuous as frames move between
/// keyframes. M >= 0, sigma > 0; otherwise {1, 0}.
CLEARROUTE_DEFORM_EXPORT std::vector<double> gaussianWeights(int m, double sigmaFrames, double phase = 0);
/// The same weights into `out` (its memory reused).
CLEARROUTE_DEFORM_EXPORT void gaussianWeights(int m, double sigmaFrames, double phase, std::vector<double>& out);

/// The blended field: sum of weights[k] * fields[k], on the lattice of `base` (the current
/// frame's, whose domain covers its deformation area). Fields that are null are skipped (frames
/// before the start or after the end of the drive), and the remaining weights renormalised so
/// they still sum to one. Errors: sizes differ, or lattices not on one knot grid.
CLEARROUTE_DEFORM_EXPORT Result<MbaLattice> blendFields(const MbaLattice& base, std::span<const MbaLattice* const> fields,
                               std::span<const double> weights);
/// The same blend into `out` (its memory reused, so a steady caller allocates nothing).
CLEARROUTE_DEFORM_EXPORT ErrorList blendFields(const MbaLattice& base, std::span<const MbaLattice* const> fields, std::span<const double> weights,
                      MbaLattice& out);

}  // namespace clearroute::detail
