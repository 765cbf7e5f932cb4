// Where a DeepSDF family loses a shape (issue 24; results/sdf/chairs_v2/NOTES.md): per training
// shape of a family, from its samples (surfsup sdf-samples) and the family file (surfsup train-sdf):
//   inside   share of the near samples inside the solid (few: the shape is made of thin parts)
//   depth99  99th percentile of the inside samples' depth (m -> mm): how thick the parts are
//   lost     share of the inside samples the family decodes as outside (F > 0 at the shape's code)
//   ambig    share of the near samples whose winding number is ambiguous (0.25 < |w| < 0.75)
//   surf     mean |F| of the decoded shape on the mesh's surface samples (mm)
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -DNDEBUG -DTOML_HEADER_ONLY=0 -DTOML_SHARED_LIB=1 -DFMT_SHARED -std=c++20 -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/family_thin_parts.cpp -o /tmp/family_thin_parts build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -fopenmp
//   /tmp/family_thin_parts data/sdf/chairs results/sdf/chairs/chairs.h5
// (-march=native and the defines as the library was built: without them Eigen's layouts differ.)
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "io/mesh_io.h"
#include "sdf/deep_sdf.h"
#include "sdf/neural_sdf.h"
#include "sdf/shape_samples.h"
#include "sdf/winding_number.h"

using namespace surfsup;

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s SAMPLES_DIR FAMILY.h5\n", argv[0]);
    return 2;
  }
  const sdf::DeepSdfFamily family = sdf::DeepSdfFamily::load(argv[2]);
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.path().extension() == ".h5") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::printf("| shape | inside | depth99 (mm) | lost | ambig | surf (mm) |\n|---|---:|---:|---:|---:|---:|\n");
  for (const auto& f : files) {
    const sdf::ShapeSamples s = sdf::ShapeSamples::load(f);
    if (std::find(family.names.begin(), family.names.end(), s.name) == family.names.end()) continue;  // held out
    const sdf::NeuralSdf decoded(family.decode(family.code_of(s.name)));
    const sdf::Points near = s.points.topRows(s.near);
    Eigen::VectorXd F, Fs, w;
    decoded.values(near, F);
    decoded.values(s.surface, Fs);
    sdf::WindingNumberTree(io::read_mesh(std::filesystem::path(f).replace_extension(".obj"))).evaluate(near, w);
    std::vector<double> depth;
    int lost = 0, ambiguous = 0;
    for (int i = 0; i < s.near; ++i) {
      if (s.sdf[i] < 0) {
        depth.push_back(-s.sdf[i]);
        lost += F[i] > 0;
      }
      ambiguous += std::abs(w[i]) > 0.25 && std::abs(w[i]) < 0.75;
    }
    std::printf("| %s | %.3f | %.1f | %.3f | %.3f | %.1f |\n", s.name.c_str(), double(depth.size()) / s.near,
                1e3 * quantile(depth, 0.99), depth.empty() ? 0.0 : double(lost) / double(depth.size()),
                double(ambiguous) / s.near, 1e3 * Fs.cwiseAbs().mean());
  }
}
