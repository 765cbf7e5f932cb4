// Spurious decoded surface of DeepSDF families (issue 24; results/sdf/chairs_v2/far_surface.md,
// results/sdf/chairs_v3/far_surface.md): for each training shape of the first family, the share of
// the vertices of its decoded surface (marching cubes, 96 cells along each family's box) farther
// than 3 cm from the placed mesh ("far"; a thickening by min_thickness / 2 = 7.5 mm stays below
// 3 cm), and the share of vertices that are far and lie outside the mesh's box grown by the
// samples' padding (5 cm), where the shape's near and volume samples do not reach ("beyond"), for
// every family given. Build as scripts/analysis/family_thin_parts.cpp (the same libraries), run:
//   /tmp/family_far_surface data/sdf/chairs results/sdf/chairs/chairs.h5 results/sdf/chairs_v2/chairs.h5 ...
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "io/mesh_io.h"
#include "sdf/deep_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/mesh_distance.h"
#include "sdf/neural_sdf.h"
using namespace surfsup;
int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SAMPLES_DIR FAMILY.h5...\n", argv[0]);
    return 2;
  }
  const char* dir = argv[1];
  const double padding = 0.05, far_m = 0.03;
  std::vector<sdf::DeepSdfFamily> fams;
  for (int k = 2; k < argc; ++k) fams.push_back(sdf::DeepSdfFamily::load(argv[k]));
  std::printf("| shape |");
  for (int k = 2; k < argc; ++k) std::printf(" far, beyond: %s |", argv[k]);
  std::printf("\n|---|");
  for (int k = 2; k < argc; ++k) std::printf("---:|");
  std::printf("\n");
  std::vector<double> mean_far(fams.size()), mean_beyond(fams.size());
  for (const auto& name : fams[0].names) {
    const io::TriangleMesh mesh = io::read_mesh(std::filesystem::path(dir) / (name + ".obj"));
    const sdf::MeshDistance md(mesh, false);
    const Eigen::Array3d lo = mesh.vertices.colwise().minCoeff().transpose().array() - padding;
    const Eigen::Array3d hi = mesh.vertices.colwise().maxCoeff().transpose().array() + padding;
    std::printf("| %s |", name.c_str());
    for (std::size_t f = 0; f < fams.size(); ++f) {
      const sdf::DeepSdfFamily& fam = fams[f];
      const sdf::NeuralSdf dec(fam.decode(fam.code_of(name)));
      const Eigen::Vector3d blo = fam.net.centre.array() - fam.net.scale, bhi = fam.net.centre.array() + fam.net.scale;
      const io::TriangleMesh m = sdf::mesh_sdf(dec, blo, bhi, 96);
      Eigen::VectorXd d;
      md.signed_distances(m.vertices, d);
      int far = 0, beyond = 0;
      for (Eigen::Index i = 0; i < d.size(); ++i)
        if (std::abs(d[i]) > far_m) {
          ++far;
          const Eigen::Array3d p = m.vertices.row(i).transpose().array();
          beyond += (p < lo).any() || (p > hi).any();
        }
      const double n = std::max<double>(1.0, static_cast<double>(d.size()));
      std::printf(" %.3f, %.3f |", far / n, beyond / n);
      mean_far[f] += far / n / static_cast<double>(fams[0].names.size());
      mean_beyond[f] += beyond / n / static_cast<double>(fams[0].names.size());
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  std::printf("| **mean** |");
  for (std::size_t f = 0; f < fams.size(); ++f) std::printf(" %.4f, %.4f |", mean_far[f], mean_beyond[f]);
  std::printf("\n");
}
