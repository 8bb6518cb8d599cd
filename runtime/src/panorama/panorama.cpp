// The variational panorama solver (Degener & Klein 2009): input checks, the public energy
// evaluation, and the coarse-to-fine L-BFGS minimisation over a control-grid displacement
// (control_grid.h). The paper's text stops before its optimiser (Sec. 4); the control grid, its
// refinement and the use of L-BFGS are ours (see panorama.h).
#include "control_grid.h"
#include "panorama_energy.h"

#include <LBFGS.h>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <string>

namespace clearroute {
namespace {

using detail::ControlGrid;
using detail::EnergyModel;
using detail::TermSelection;

std::string num(double x) { return std::to_string(x); }

bool positiveFinite(double x) { return x > 0 && std::isfinite(x); }

std::size_t vertexCount(const PanoramaRegion& r) {
  return r.nx > 0 && r.ny > 0 ? static_cast<std::size_t>(r.nx) * static_cast<std::size_t>(r.ny) : 0;
}

/// The checks on `deformed` shared by the two evaluation entry points.
ErrorList validateDeformed(const PanoramaRegion& region, std::span<const double> deformed) {
  ErrorList errs;
  if (deformed.size() != 3 * vertexCount(region)) {
    errs.addError("panorama: deformed positions hold " + std::to_string(deformed.size()) + " values, expected 3 * " +
                  std::to_string(vertexCount(region)));
    return errs;
  }
  for (double v : deformed)
    if (!std::isfinite(v)) {
      errs.addError("panorama: non-finite deformed position");
      break;
    }
  return errs;
}

TermSelection totalSelection(const PanoramaWeights& w) {
  TermSelection s;
  s.gradientWeight = {w.curvature, w.tangential, w.screen, w.backFace, w.occlusion, w.anchor};
  return s;
}

PanoramaEnergies toEnergies(const std::array<double, kPanoramaTermCount>& v, const PanoramaWeights& w) {
  PanoramaEnergies e;
  e.curvature = v[0];
  e.tangential = v[1];
  e.screen = v[2];
  e.backFace = v[3];
  e.occlusion = v[4];
  e.anchor = v[5];
  e.total = w.curvature * v[0] + w.tangential * v[1] + w.screen * v[2] + w.backFace * v[3] + w.occlusion * v[4] +
            w.anchor * v[5];
  return e;
}

/// The objective on one level: the variables are the free components of the control grid's free
/// node values (control_grid.h) in units of the grid spacing, so the first L-BFGS step, of unit
/// length, moves the terrain by about a cell whatever the spacing.
class LevelObjective {
 public:
  LevelObjective(const EnergyModel& model, const ControlGrid& grid, std::array<bool, 3> free)
      : model_(model), grid_(grid), free_(free) {
    for (bool f : free_) nFree_ += f ? 1 : 0;
    const std::size_t n = static_cast<std::size_t>(model.nx) * static_cast<std::size_t>(model.ny);
    deformed_.resize(3 * n);
    displacement_.resize(3 * n);
    gradX_.resize(3 * n);
    gradQ_.resize(3 * grid.freeNodes());
    selection_ = totalSelection(model.options.weights);
  }

  [[nodiscard]] Eigen::Index variableCount() const {
    return static_cast<Eigen::Index>(grid_.freeNodes()) * nFree_;
  }

  /// Free node values (xyz per free node, metres) from the variables.
  [[nodiscard]] std::vector<double> nodesFromVariables(const Eigen::VectorXd& x) const {
    std::vector<double> q(3 * grid_.freeNodes(), 0.0);
    Eigen::Index k = 0;
    for (std::size_t node = 0; node < grid_.freeNodes(); ++node)
      for (std::size_t c = 0; c < 3; ++c)
        if (free_[c]) q[3 * node + c] = x[k++] * model_.spacing;
    return q;
  }

  [[nodiscard]] Eigen::VectorXd variablesFromNodes(std::span<const double> q) const {
    Eigen::VectorXd x(variableCount());
    Eigen::Index k = 0;
    for (std::size_t node = 0; node < grid_.freeNodes(); ++node)
      for (std::size_t c = 0; c < 3; ++c)
        if (free_[c]) x[k++] = q[3 * node + c] / model_.spacing;
    return x;
  }

  /// The control grid's field u at the vertices for free node values q, and the positions
  /// x_B = x_A + tau u (tau: the border taper). u, untapered, is what the next level fits.
  void deform(std::span<const double> q, std::vector<double>& u, std::vector<double>& xb) const {
    u.resize(model_.rest.size());
    xb.resize(model_.rest.size());
    detail::evaluateGrid(grid_, q, u);
    for (std::size_t k = 0; k < xb.size(); ++k) xb[k] = model_.rest[k] + model_.taper[k / 3] * u[k];
  }

  /// LBFGS++'s objective: value, and the gradient w.r.t. the variables. Remembers the best point.
  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    ++evaluations_;
    deform(nodesFromVariables(x), displacement_, deformed_);
    const auto values = detail::evaluateTerms(model_, deformed_, selection_, gradX_);
    const PanoramaEnergies e = toEnergies(values, model_.options.weights);
    // Chain rule through the taper and the (linear) control grid, then the variables' scale.
    for (std::size_t k = 0; k < gradX_.size(); ++k) gradX_[k] *= model_.taper[k / 3];
    detail::evaluateGridTranspose(grid_, gradX_, gradQ_);
    grad.resize(x.size());
    Eigen::Index k = 0;
    for (std::size_t node = 0; node < grid_.freeNodes(); ++node)
      for (std::size_t c = 0; c < 3; ++c)
        if (free_[c]) grad[k++] = gradQ_[3 * node + c] * model_.spacing;
    if (std::isfinite(e.total) && (!hasBest_ || e.total < bestValue_)) {
      hasBest_ = true;
      bestValue_ = e.total;
      best_ = x;
    }
    return std::isfinite(e.total) ? e.total : std::numeric_limits<double>::infinity();
  }

  /// Called by CountingLineSearch after each accepted step.
  void countIteration() { ++iterations_; }
  [[nodiscard]] int iterations() const { return iterations_; }

  [[nodiscard]] bool hasBest() const { return hasBest_; }
  [[nodiscard]] const Eigen::VectorXd& best() const { return best_; }
  [[nodiscard]] int evaluations() const { return evaluations_; }

 private:
  const EnergyModel& model_;
  const ControlGrid& grid_;
  std::array<bool, 3> free_;
  int nFree_ = 0;
  TermSelection selection_;
  std::vector<double> deformed_, displacement_, gradX_, gradQ_;
  bool hasBest_ = false;
  double bestValue_ = 0;
  Eigen::VectorXd best_;
  int evaluations_ = 0;
  int iterations_ = 0;
};

/// LBFGS++'s backtracking line search (Wolfe conditions), telling the objective each time an
/// iteration's step is accepted: LBFGS++ reports no iteration count when it throws, and the
/// solver needs one to keep each level within maxIterationsPerLevel across restarts.
template <typename Scalar>
class CountingLineSearch {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  template <typename Foo>
  static void LineSearch(Foo& f, Scalar& fx, Vector& x, Vector& grad, Scalar& step, const Vector& drt,
                         const Vector& xp, const LBFGSpp::LBFGSParam<Scalar>& param) {
    LBFGSpp::LineSearchBacktracking<Scalar>::LineSearch(f, fx, x, grad, step, drt, xp, param);
    f.countIteration();
  }
};

/// Trial steps per line search (LBFGS++'s default). Near a level's optimum the C1 terms (the
/// occlusion column's compact weights) make the Wolfe conditions hard to meet; a failed search
/// costs this many evaluations before the restart.
constexpr int kMaxLineSearchSteps = 20;

/// L-BFGS restarts allowed per level after a line-search failure (the memory is reset and the
/// search continues from the best point, within the level's iteration budget).
constexpr int kMaxRestartsPerLevel = 3;

}  // namespace

ErrorList validate(const PanoramaOptions& o) {
  ErrorList errs;
  const PanoramaWeights& w = o.weights;
  for (auto [name, value] : {std::pair{"curvature", w.curvature}, std::pair{"tangential", w.tangential},
                             std::pair{"screen", w.screen}, std::pair{"backFace", w.backFace},
                             std::pair{"occlusion", w.occlusion}, std::pair{"anchor", w.anchor}})
    if (!(value >= 0) || !std::isfinite(value))
      errs.addError(std::string("panorama options: weights.") + name + " " + num(value) + " must be finite and >= 0");
  for (auto [name, value] : {std::pair{"alphaLength", o.alphaLength}, std::pair{"alphaArea", o.alphaArea},
                             std::pair{"alphaAngle", o.alphaAngle}})
    if (!(value >= 0) || !std::isfinite(value))
      errs.addError(std::string("panorama options: ") + name + " " + num(value) + " must be finite and >= 0");
  if (!(o.alphaLength + o.alphaArea > 0))
    errs.addError("panorama options: alphaLength + alphaArea must be > 0 (the 1/d barrier)");
  for (auto [name, value] :
       {std::pair{"screenFullPixelsPerCell", o.screenFullPixelsPerCell}, std::pair{"hullSteepness", o.hullSteepness},
        std::pair{"occSigmaPx", o.occSigmaPx}, std::pair{"occColumnHalfWidthPx", o.occColumnHalfWidthPx},
        std::pair{"occDepthRampCells", o.occDepthRampCells}, std::pair{"gradientTolerance", o.gradientTolerance}})
    if (!positiveFinite(value)) errs.addError(std::string("panorama options: ") + name + " " + num(value) + " must be finite and > 0");
  if (!(o.occColumnMinCells >= 0) || !std::isfinite(o.occColumnMinCells))
    errs.addError("panorama options: occColumnMinCells " + num(o.occColumnMinCells) + " must be finite and >= 0");
  if (!positiveFinite(o.anchorFraction))
    errs.addError("panorama options: anchorFraction " + num(o.anchorFraction) + " must be finite and > 0");
  if (!(o.borderTaperFraction >= 0 && o.borderTaperFraction < 0.5))
    errs.addError("panorama options: borderTaperFraction " + num(o.borderTaperFraction) + " must lie in [0, 0.5)");
  if (!(o.screenMarginFraction >= 0 && o.screenMarginFraction < 0.5))
    errs.addError("panorama options: screenMarginFraction " + num(o.screenMarginFraction) + " must lie in [0, 0.5)");
  if (!std::isfinite(o.occOffsetSigmas)) errs.addError("panorama options: occOffsetSigmas must be finite");
  if (!(o.relativeDecreaseTolerance >= 0) || !std::isfinite(o.relativeDecreaseTolerance))
    errs.addError("panorama options: relativeDecreaseTolerance " + num(o.relativeDecreaseTolerance) +
                  " must be finite and >= 0");
  if (o.controlSpacingVertices < 1)
    errs.addError("panorama options: controlSpacingVertices " + std::to_string(o.controlSpacingVertices) + " must be >= 1");
  if (o.levels < 1) errs.addError("panorama options: levels " + std::to_string(o.levels) + " must be >= 1");
  if (o.maxIterationsPerLevel < 1)
    errs.addError("panorama options: maxIterationsPerLevel " + std::to_string(o.maxIterationsPerLevel) + " must be >= 1");
  if (!o.freeEast && !o.freeNorth && !o.freeUp)
    errs.addError("panorama options: at least one of freeEast, freeNorth, freeUp must be true");
  return errs;
}

ErrorList validate(const PanoramaRegion& region, const CameraView& camera, const PanoramaOptions& options) {
  ErrorList errs = validate(options);
  if (region.nx < 2 || region.ny < 2) {
    errs.addError("panorama: grid " + std::to_string(region.nx) + " x " + std::to_string(region.ny) +
                  " vertices; need at least 2 x 2");
    return errs;
  }
  const std::size_t n = vertexCount(region);
  if (!positiveFinite(region.spacingM)) errs.addError("panorama: spacingM " + num(region.spacingM) + " must be finite and > 0");
  if (region.positions.size() != 3 * n)
    errs.addError("panorama: positions hold " + std::to_string(region.positions.size()) + " floats, expected 3 * " +
                  std::to_string(region.nx) + " * " + std::to_string(region.ny) + " = " + std::to_string(3 * n));
  if (region.feature.size() != n)
    errs.addError("panorama: feature map holds " + std::to_string(region.feature.size()) + " values, expected " +
                  std::to_string(region.nx) + " * " + std::to_string(region.ny) + " = " + std::to_string(n));
  if (camera.width <= 0 || camera.height <= 0)
    errs.addError("panorama: camera viewport " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                  " must be positive");
  bool finiteCamera = true;
  for (double v : camera.view) finiteCamera = finiteCamera && std::isfinite(v);
  for (double v : camera.projection) finiteCamera = finiteCamera && std::isfinite(v);
  if (!finiteCamera) errs.addError("panorama: camera matrices are not finite");
  if (errs.hasErrors()) return errs;

  for (float v : region.positions)
    if (!std::isfinite(v)) {
      errs.addError("panorama: non-finite vertex position");
      break;
    }
  std::size_t featureCount = 0;
  bool featureRange = true;
  for (float f : region.feature) {
    if (!(f >= 0 && f <= 1)) featureRange = false;
    if (f > 0) ++featureCount;
  }
  if (!featureRange) errs.addError("panorama: feature values must lie in [0, 1] (and be finite)");
  if (featureCount == 0) errs.addError("panorama: empty feature set (no vertex has f > 0)");
  if (errs.hasErrors()) return errs;

  // Degenerate rest triangles would make g_A singular.
  const EnergyModel model = detail::buildModel(region, camera, options);
  for (const auto& r : model.restTriangles)
    if (!(r.detA > 0)) {
      errs.addError("panorama: the rest surface has a degenerate triangle (coincident vertices)");
      break;
    }

  // The camera must see the region, and some of its features.
  if (std::none_of(model.feature.begin(), model.feature.end(), [](double f) { return f > 0; })) {
    errs.addError("panorama: every feature vertex lies on the region's border, where the border taper holds the "
                  "terrain (borderTaperFraction)");
    return errs;
  }
  std::size_t inView = 0, featuresInView = 0;
  for (std::size_t v = 0; v < n; ++v) {
    const double* p = &model.rest[3 * v];
    std::array<double, 4> c{};
    for (std::size_t r = 0; r < 4; ++r)
      c[r] = model.projector.clipFromWorld[r] * p[0] + model.projector.clipFromWorld[4 + r] * p[1] +
             model.projector.clipFromWorld[8 + r] * p[2] + model.projector.clipFromWorld[12 + r];
    if (!(c[3] > 0)) continue;
    if (std::abs(c[0]) <= c[3] && std::abs(c[1]) <= c[3] && std::abs(c[2]) <= c[3]) {
      ++inView;
      if (model.feature[v] > 0) ++featuresInView;
    }
  }
  if (inView == 0)
    errs.addError("panorama: the camera does not see the region (no vertex inside the view frustum); is it looking away?");
  else if (featuresInView == 0)
    errs.addError("panorama: no feature vertex lies inside the view frustum");
  return errs;
}

Result<PanoramaEnergies> evaluatePanoramaEnergies(const PanoramaRegion& region, const CameraView& camera,
                                                  const PanoramaOptions& options, std::span<const double> deformed) {
  Result<PanoramaEnergies> out;
  out.errors = validate(region, camera, options);
  if (!out.errors.hasErrors()) out.errors.merge(validateDeformed(region, deformed));
  if (out.errors.hasErrors()) return out;
  const EnergyModel model = detail::buildModel(region, camera, options);
  const auto values = detail::evaluateTerms(model, deformed, TermSelection{}, {});
  out.value = toEnergies(values, options.weights);
  return out;
}

Result<PanoramaTermGradient> evaluatePanoramaTerm(const PanoramaRegion& region, const CameraView& camera,
                                                  const PanoramaOptions& options, PanoramaTerm term,
                                                  std::span<const double> deformed) {
  Result<PanoramaTermGradient> out;
  out.errors = validate(region, camera, options);
  if (!out.errors.hasErrors()) out.errors.merge(validateDeformed(region, deformed));
  if (out.errors.hasErrors()) return out;
  const EnergyModel model = detail::buildModel(region, camera, options);
  TermSelection sel;
  const auto k = static_cast<std::size_t>(term);
  sel.evaluate.fill(false);
  sel.evaluate[k] = true;
  sel.gradientWeight[k] = 1.0;
  PanoramaTermGradient g;
  g.gradient.assign(deformed.size(), 0.0);
  g.value = detail::evaluateTerms(model, deformed, sel, g.gradient)[k];
  out.value = std::move(g);
  return out;
}

Result<PanoramaResult> solvePanorama(const PanoramaRegion& region, const CameraView& camera,
                                     const PanoramaOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  Result<PanoramaResult> out;
  out.errors = validate(region, camera, options);
  if (out.errors.hasErrors()) return out;
  const EnergyModel model = detail::buildModel(region, camera, options);
  const std::array<bool, 3> free{options.freeEast, options.freeNorth, options.freeUp};

  PanoramaResult res;
  res.before = toEnergies(detail::evaluateTerms(model, model.rest, TermSelection{}, {}), options.weights);

  // The control grid's (untapered) field carried from level to level, xyz per vertex (metres);
  // the identity first.
  std::vector<double> displacement(model.rest.size(), 0.0);
  std::vector<double> deformed = model.rest;
  std::vector<double> finestNodes;
  ControlGrid grid;
  int spacing = options.controlSpacingVertices;
  for (int level = 0; level < options.levels; ++level, spacing = std::max(1, spacing / 2)) {
    grid = detail::makeControlGrid(options.controlBasis, region.nx, region.ny, spacing, options.fixBoundary);
    LevelObjective objective(model, grid, free);
    if (objective.variableCount() == 0) {
      std::vector<double> q;  // no free node: the displacement is zero
      out.errors.addWarning("panorama: level " + std::to_string(level) +
                            " has no movable control node (all on the pinned border); skipped");
      res.iterationsPerLevel.push_back(0);
      res.evaluationsPerLevel.push_back(0);
      objective.deform(q, displacement, deformed);
      finestNodes = detail::allNodeValues(grid, q);
      continue;
    }
    std::vector<double> q = detail::fitGrid(grid, displacement);
    Eigen::VectorXd x = objective.variablesFromNodes(q);
    LBFGSpp::LBFGSParam<double> param;
    param.epsilon = options.gradientTolerance;
    param.epsilon_rel = options.gradientTolerance;
    param.past = options.relativeDecreaseTolerance > 0 ? 3 : 0;
    param.delta = options.relativeDecreaseTolerance;
    // Wolfe conditions keep the curvature pairs positive (y^T s > 0) on this nonconvex energy.
    param.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_WOLFE;
    param.max_linesearch = kMaxLineSearchSteps;

    for (int attempt = 0; attempt <= kMaxRestartsPerLevel && objective.iterations() < options.maxIterationsPerLevel;
         ++attempt) {
      param.max_iterations = options.maxIterationsPerLevel - objective.iterations();
      LBFGSpp::LBFGSSolver<double, CountingLineSearch> solver(param);
      double fx = 0;
      try {
        solver.minimize(objective, x, fx);
        break;  // converged or out of iterations
      } catch (const std::exception& ex) {
        // LBFGS++ leaves x at its last trial point; carry on from the best point seen, with a
        // fresh memory (the curvature pairs near a line-search failure are unreliable).
        if (objective.hasBest()) x = objective.best();
        if (attempt == kMaxRestartsPerLevel)
          out.errors.addWarning("panorama: level " + std::to_string(level) + " stopped early after " +
                                std::to_string(kMaxRestartsPerLevel) + " restarts: " + ex.what());
      }
    }
    if (objective.hasBest()) x = objective.best();
    q = objective.nodesFromVariables(x);
    objective.deform(q, displacement, deformed);
    finestNodes = detail::allNodeValues(grid, q);
    res.iterationsPerLevel.push_back(objective.iterations());
    res.evaluationsPerLevel.push_back(objective.evaluations());
  }
  res.after = toEnergies(detail::evaluateTerms(model, deformed, TermSelection{}, {}), options.weights);
  res.positions.assign(deformed.begin(), deformed.end());
  res.controlNx = static_cast<int>(grid.x.nodePosition.size());
  res.controlNy = static_cast<int>(grid.y.nodePosition.size());
  res.controlSpacingVertices = grid.x.spacing;
  res.controlDisplacement = std::move(finestNodes);
  res.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.value = std::move(res);
  return out;
}

}  // namespace clearroute
