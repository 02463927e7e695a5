// Compression of a re-parameterised fine-motion path to key locations
// (workcell paper §5.1: locations stored "from a minimum of 10 % of the total
// arc length in areas of infinite [radius of] curvature, i.e. straight line
// motion, to a maximum of every 1 % of the total arc length" where the path
// bends most; a 4 cm strategy gets keys ~4 mm apart on straight parts and
// never closer than 0.4 mm).
//
// The rule, exactly. L = total arc length, Δmax = max_spacing_fraction·L,
// Δmin = min_spacing_fraction·L.
//  1. Curvature κ_i at each resampled point: the angle between the chords
//     p_i − p_{i−w} and p_{i+w} − p_i divided by their mean length, with w
//     the number of samples in Δmax/2 (within w of an end, where a chord
//     would be short and noisy, the nearest full-window value holds). Δmax/2 is the scale at which
//     a straight step would cut a bend; it keeps tracker jitter left after the low-pass out of the
//     estimate, and a sharp corner still peaks exactly at the corner.
//  2. Normalised curvature c_i = clamp((κ_i − κ_s) / (κ_max − κ_s), 0, 1),
//     with κ_s = straight_turn_rad / Δmax (default 10° per maximal step: a
//     step of Δmax = 4 mm then strays at most Δmax·θ/8 ≈ 0.09 mm from the
//     path, below the Leap Motion's static accuracy of ~0.2 mm, Weichert et
//     al. 2013, and above what its filtered jitter turns on that scale):
//     curvature below κ_s counts as straight, the path's highest curvature
//     gets the densest spacing. If κ_max ≤ κ_s the whole path is straight.
//  3. Local spacing Δ_i = Δmax − (Δmax − Δmin)·c_i (linear between the bounds).
//  4. Keys from s = 0: the next key is at s + Δ, with Δ the largest step not
//     exceeding the local spacing anywhere in [s, s + Δ] (look-ahead, so a bend
//     is not stepped over; keys sit on resampled points, rounded forward).
//     The end of the path is always a key; a last gap shorter than Δmin is
//     merged into the one before, so the last gap lies in [Δmin, Δ + Δmin).
#pragma once

#include <vector>

#include "server/analysis/arc_length.h"
#include "server/common/status.h"

namespace democap::analysis {

struct KeyLocationSettings {
  double max_spacing_fraction = 0.10;  // on straight parts (§5.1)
  double min_spacing_fraction = 0.01;  // at the highest curvature (§5.1)
  double straight_turn_rad = 10.0 * 3.14159265358979323846 / 180.0;
};

struct KeyLocation {
  double s_fraction = 0;  // arc length from the start over the total, [0, 1]
  double t_s = 0;         // time the demonstration passed here
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();     // in the input's frame
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();  // in the input's frame
  double curvature_1_m = 0;                                // κ at this key
};

// Curvature per sample of an arc-length path (rule step 1); window = w samples.
std::vector<double> PathCurvature(const std::vector<ArcSample>& path, int window);

// Key locations of a path from ResampleByArcLength (equal arc-length steps).
// InvalidArgument for fewer than 2 samples, a path not starting at s = 0, or
// spacing fractions outside 0 < min ≤ max ≤ 1.
Result<std::vector<KeyLocation>> ExtractKeyLocations(const std::vector<ArcSample>& path,
                                                     const KeyLocationSettings& settings = {});

}  // namespace democap::analysis
