// Stage "check_settings": every bake setting checked before any input is opened or any file
// written, so a bad option value is always exit 2 (ExitCode::Usage) with a message naming the
// option, never a crash, an "internal error" or a bake that runs for days.
#pragma once

#include "bake.h"

namespace clearroute::bake {

/// The most cells a tile side may have: (1024 + 1)^2 = 1,050,625 vertices per tile, about 14 MB
/// of GLB and 40 MB decoded, which still fits the runtime's default 64 MB tile cache; the
/// default 256 makes 0.9 MB tiles. Beyond it one tile's encoding alone needed over 1 GB.
inline constexpr int kMaxTileCells = 1024;

/// The largest --void-search, cells: it is also every tile's read margin on each side, so a tile
/// reads (256 + 2 * 256)^2 posts at most. 256 cells is 12.8 km at 50 m; SRTM voids need 16.
inline constexpr int kMaxVoidSearchCells = 256;

/// The largest --silhouette-sigma and --landmark-spacing, metres: both widen every tile's read
/// margin (4 x the spacing), and anything wider than a tile is not a terrain feature.
inline constexpr double kMaxLandmarkScaleM = 5000;

/// Throws BakeError(Usage, stage "check_settings") naming the first bad option: --dem and --out
/// missing; --grid, --tile-cells, --position-step, --void-search, --view-directions,
/// --silhouette-sigma, --landmark-spacing, --threads, --plausible-heights, --max-cells out of
/// range (each documented where the setting is declared). Pure.
void checkSettings(const BakeSettings& settings);

}  // namespace clearroute::bake
