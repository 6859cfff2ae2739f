// Wavefront OBJ: single meshes and frame sequences (one .obj per frame).
//
// Reading understands exactly two kinds of lines and ignores every other line (vn, vt, vp,
// comments, o/g/s/usemtl/mtllib, l, p):
//   v x y z [...]        a vertex; extra components (w, colours) are ignored
//   f a b c [...]        a face of 1-based indices, also "a/t", "a/t/n" and "a//n";
//                        negative indices count back from the last vertex defined so far.
// A polygon face with k > 3 corners is triangulated as a fan around its first corner:
// (c0 c1 c2) (c0 c2 c3) ... (c0 c{k-1} c{k}). This is exact for convex polygons, and as a
// pure function of the index list it gives every frame the same triangles.
//
// A sequence takes its connectivity from the first frame; every later frame must have the
// same vertex count and the same face list (kInvalid naming the file and line otherwise).
// Frames are ordered by the numbers in their file names ("natural" order: 2.obj before
// 10.obj, mesh_0009 before mesh_0010).
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/animation.h"
#include "common/io.h"
#include "common/status.h"

namespace mocast::formats {

// One parsed OBJ file.
struct ObjMesh {
  std::vector<float> positions;        // 3 per vertex
  std::vector<uint32_t> triangles;     // 0-based, 3 per triangle, after fan triangulation
  std::vector<uint32_t> triangle_lines;  // 1-based source line of each triangle
  uint32_t line_count = 0;

  uint32_t num_vertices() const { return uint32_t(positions.size() / 3); }
};

// Parses OBJ text. `label` (usually the path) prefixes every error message together with
// the line: kParse for malformed numbers or short lines, kInvalid for an index out of range.
// `out` is cleared first; its capacity is reused, which matters when parsing many frames.
Status parse_obj_text(std::string_view text, const std::string& label, ObjMesh& out);

// Reads and parses one OBJ file (kIo when it cannot be read).
StatusOr<ObjMesh> read_obj_file(const std::string& path);

// The frame files of a sequence in natural order: every *.obj of a folder, or the files
// matching a pattern whose last path component holds '*' or '?' ("dir/mesh_*.obj"), or a
// single .obj file. kIo when the folder is missing or nothing matches.
StatusOr<std::vector<std::string>> list_obj_frames(const std::string& path);

// True when `a` sorts before `b` in natural order: digit runs compare by numeric value,
// everything else byte by byte; ties (e.g. "01" vs "1") fall back to plain string order.
bool natural_less(const std::string& a, const std::string& b);

// Reads a sequence given as for list_obj_frames(). The name is the folder name (the file
// stem for a single file); frame_rate is options.default_frame_rate. Files are parsed on
// several threads; the result and the reported error (the first failing frame in order)
// do not depend on the thread count.
StatusOr<Animation> read_obj_sequence(const std::string& path, const ReadOptions& options);

// The text of one OBJ file: "v" lines of `num_vertices` positions printed with the shortest
// text that reads back to the same float, then 1-based "f" lines.
std::string obj_text(const float* positions, uint32_t num_vertices, const std::vector<uint32_t>& triangles,
                     const std::string& comment);

}  // namespace mocast::formats
