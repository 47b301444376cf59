#pragma once
// A plain scalar AccumulateDepthFrame for the tests, written from the contract in projection.hpp
// and not from its implementation: every pixel in turn (depth, range, flying-pixel test, height
// band, FastAtan2, beam), every binned squared range of a beam kept and sorted, the k-th taken.
// No blocks, candidates, k-nearest insertion, rings or vectors. Its float operations are the
// contract's, in the order the library documents them (this file is compiled with
// -ffp-contract=off), so each of the library's kernels must agree with it bit for bit.
#include <vector>

#include "fusion/project/projection.hpp"

namespace fusion::test {

struct ReferenceScan {
  std::vector<float> ranges_m;     ///< per beam: the min_support_px-th nearest, +inf if fewer
  project::ProjectionStats stats;  ///< summed over the frames
  Points3f cloud_laser;            ///< the binned points, frame by frame, row-major
};

struct ReferenceFrame {
  const project::CameraRays* rays;
  DepthImageView depth;
};

ReferenceScan ReferenceProjection(const std::vector<ReferenceFrame>& frames, const project::ScanGrid& grid,
                                  const project::ProjectionOptions& options);

/// Runs every ProjectionKernel this CPU has over `frames` (accumulated in order into one
/// accumulator; once without and once with the points wanted) and expects the beams, the counts
/// and the points to equal ReferenceProjection's bit for bit (gtest expectations). Returns the
/// reference, for the caller to check that the frames mean something.
ReferenceScan ExpectEveryKernelMatchesReference(const std::vector<ReferenceFrame>& frames,
                                                const project::ScanGrid& grid,
                                                const project::ProjectionOptions& options);

}  // namespace fusion::test
