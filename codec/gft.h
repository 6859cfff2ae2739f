// Graph Fourier Transform of a mesh segment (paper §6.1, ALGORITHM.md §4).
//
// The basis of a segment is the eigenbasis of the Laplacian L = D - A of the subgraph of mesh
// edges with both ends in the segment. It is never transmitted: the decoder rebuilds it from
// the decoded connectivity and segment map, so the construction is a format rule
// (codec/FORMAT.md, "Canonical GFT basis"):
//   1. L is built in single precision from the induced subgraph (mesh_graph.h), local vertex k
//      being the k-th smallest vertex index of the segment. Single precision halves the cost of
//      the eigensolve, the client's main start-up cost; the basis is orthonormal to ~1e-5,
//      far below any quantisation step the codec uses.
//   2. Eigenpairs by Eigen's SelfAdjointEigenSolver (Householder tridiagonalisation + implicit
//      symmetric QR), eigenvalues ascending. No -ffast-math.
//   3. Eigenvalues closer than kRepeatedTolerance * max(1, lambda_max) form a group; a group of
//      m > 1 vectors is replaced by a canonical basis of the same subspace: pivoted Gram-Schmidt
//      (in double) on the columns of the group's projector, taking at each step the column of
//      largest residual norm (lowest vertex index among norms equal within a relative 1e-4).
//   4. Signs: every vector's entry of largest magnitude is made positive (the lowest index among
//      entries within a relative 1e-4 of the maximum).
// Thread safety: pure functions; bases are immutable once built.
#pragma once

#include <Eigen/Dense>
#include <atomic>
#include <cstdint>
#include <vector>

#include "codec/mesh_graph.h"
#include "common/thread_pool.h"
#include "common/timer.h"

namespace mocast {

inline constexpr double kRepeatedTolerance = 1e-5;

struct SegmentBasis {
  std::vector<double> eigenvalues;  // ascending
  Eigen::MatrixXf vectors;          // n x n, column k is the k-th eigenvector (orthonormal)
  uint32_t size() const { return uint32_t(eigenvalues.size()); }
};

// Canonical GFT basis of the segment `vertices` (ascending, unique global indices).
SegmentBasis build_segment_basis(const VertexAdjacency& adjacency, const std::vector<uint32_t>& vertices);

// Bases for a list of segments that may repeat (clusters often share a segment): one solve per
// distinct vertex set, basis_of_segment[i] indexing `bases` for segments[i].
struct SharedBases {
  std::vector<SegmentBasis> bases;
  std::vector<uint32_t> basis_of_segment;
};
// Each basis is computed by the same single-threaded routine, so the result does not depend on
// the pool. Runs on `pool` and the calling thread.
SharedBases build_shared_bases(const VertexAdjacency& adjacency,
                               const std::vector<const std::vector<uint32_t>*>& segments, ThreadPool& pool);

// build_shared_bases in the background: the constructor starts the pool's workers on the bases
// (largest first), finish() has the calling thread join in and returns the bases, the same as
// build_shared_bases gives. Lets a caller with other work (the decoder's SPIHT decoding) use
// every core. `adjacency`, the segments and the pool must outlive the build. A build destroyed
// before finish() is abandoned: no further basis is started, the ones in progress are waited for.
class SharedBasesBuild {
 public:
  SharedBasesBuild(const VertexAdjacency& adjacency, const std::vector<const std::vector<uint32_t>*>& segments,
                   ThreadPool& pool);
  SharedBasesBuild(const SharedBasesBuild&) = delete;
  SharedBasesBuild& operator=(const SharedBasesBuild&) = delete;

  SharedBases finish();  // once
  // Wall time from the start to the last basis built (valid after finish()).
  double seconds() const { return seconds_; }

 private:
  const VertexAdjacency& adjacency_;
  std::vector<const std::vector<uint32_t>*> to_build_;  // the distinct vertex sets: result_.bases
  std::vector<size_t> order_;                           // indices into to_build_, largest first
  SharedBases result_;
  Stopwatch clock_;
  std::atomic<size_t> done_{0};
  double seconds_ = 0;  // written by the thread that completes the last basis
  ParallelJob job_;     // last: abandoned before the members it uses are destroyed
};

}  // namespace mocast
