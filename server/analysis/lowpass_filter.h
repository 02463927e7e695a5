// Zero-phase FFT low-pass filtering of demonstrated trajectories (workcell
// paper §5.1: "applying an FFT to the data and then applying a low-pass filter
// in the frequency domain ... cut-off frequency variable to accommodate
// different users (10 Hz is used in Figure 5)").
//
// The filter multiplies the spectrum by a real, even gain, so it shifts no
// phase. Gain: 1 up to 0.75·f_c, a raised-cosine roll-off to 0 at 1.25·f_c
// (0.5 at f_c), 0 above. The smooth roll-off avoids the ringing of a brick
// wall; ±25 % keeps 2 Hz hand motion untouched and removes 25 Hz jitter at
// the 10 Hz default. Ends: the line through the two end samples is taken
// out, the residual (zero at both ends) is padded on each side with its point
// reflection (r[−k] = −r[k]), which continues value and slope, then with
// zeros up to a 2^a·3^b·5^c length for kissfft; the line is added back. So
// the ends keep their recorded positions, constant-velocity motion passes
// exactly, and neither the ends nor the FFT's wrap-around ring. The price: an
// end sample is trusted as it is, so pure jitter at the very end (within
// about one cut-off period) is not removed.
#pragma once

#include <vector>

#include "server/analysis/timed_pose.h"
#include "server/common/status.h"

namespace democap::analysis {

inline constexpr double kDefaultCutoffHz = 10.0;

// Gain of the filter at frequency f_hz for cut-off cutoff_hz (see above).
double LowPassGain(double f_hz, double cutoff_hz);

// Filters a uniformly sampled signal. Any length ≥ 1 (lengths 1 and 2 are
// returned unchanged: they hold no frequency content to remove).
// InvalidArgument when sample_rate_hz or cutoff_hz is not finite and positive.
Result<std::vector<double>> LowPass(const std::vector<double>& x, double sample_rate_hz,
                                    double cutoff_hz);

// Filters a trajectory sampled at uniform times (as democap's 20 ms ticks):
// positions component-wise; orientations as quaternions made continuous by
// sign alignment (q_k·q_{k−1} ≥ 0), filtered component-wise and renormalised.
// The quaternion route, rather than rotation vectors about a reference, has
// no singularity for rotations beyond π (a screw driven several turns) and,
// for the small rotation per cut-off period of a hand, equals filtering the
// rotation vector to first order. A sample whose filtered quaternion norm
// falls below 0.5 (only a rotation faster than the cut-off) keeps its raw
// orientation. InvalidArgument for non-increasing or non-uniform times
// (a step more than 10 % off the mean) or a bad cut-off.
Result<Trajectory> LowPassTrajectory(const Trajectory& in, double cutoff_hz);

}  // namespace democap::analysis
