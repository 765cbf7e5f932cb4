// Spurious decoded surface of DeepSDF families (issue 24; results/sdf/chairs_v2/far_surface.md): for
// each training shape of the first family, the share of the vertices of its decoded surface
// (marching cubes, 96 cells along each family's box) farther than 3 cm from the placed mesh, for
// every family given: floaters and misplaced parts (a thickening by min_thickness / 2 = 7.5 mm
// stays below 3 cm). Build as scripts/analysis/family_thin_parts.cpp (the same libraries), run:
//   /tmp/family_far_surface data/sdf/chairs results/sdf/chairs/chairs.h5 results/sdf/chairs_v2/chairs.h5
#include <cstdio>
#include <filesystem>
#include <vector>
#include <algorithm>
#include "io/mesh_io.h"
#include "sdf/deep_sdf.h"
#include "sdf/neural_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/mesh_distance.h"
using namespace surfsup;
int main(int argc, char** argv) {
  const char* dir = argv[1];
  std::vector<sdf::DeepSdfFamily> fams;
  for (int k = 2; k < argc; ++k) fams.push_back(sdf::DeepSdfFamily::load(argv[k]));
  std::printf("| shape | share of decoded vertices > 3 cm from the mesh: v1 | v2 |\n|---|---:|---:|\n");
  for (const auto& name : fams[0].names) {
    const sdf::MeshDistance md(io::read_mesh(std::filesystem::path(dir) / (name + ".obj")), false);
    std::printf("| %s |", name.c_str());
    for (auto& fam : fams) {
      const sdf::NeuralSdf dec(fam.decode(fam.code_of(name)));
      const auto& net = fam.net;
      const Eigen::Vector3d lo = net.centre.array() - net.scale, hi = net.centre.array() + net.scale;
      const io::TriangleMesh m = sdf::mesh_sdf(dec, lo, hi, 96);
      Eigen::VectorXd d; md.signed_distances(m.vertices, d);
      int far = 0; for (int i = 0; i < d.size(); ++i) far += std::abs(d[i]) > 0.03;
      std::printf(" %.3f |", d.size() ? double(far) / d.size() : 0.0);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
}
