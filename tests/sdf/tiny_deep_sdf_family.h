#pragma once
// A small DeepSDF family for tests: two shapes, "sphere" (radius 0.2) and "box" (0.4 x 0.3 x 0.2),
// fitted for 30 steps with 4-entry codes; its shapes need not be good, only a network. Written
// once per process to <temp>/<dir_name>/family.h5 (the first caller's dir_name).
#include <filesystem>
#include <string>
#include <vector>

#include "sdf/deep_sdf_fit.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/shape_samples.h"

namespace surfsup::sdf::test {

inline const std::filesystem::path& tiny_deep_sdf_family(const std::string& dir_name) {
  static const std::filesystem::path path = [&] {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / dir_name;
    std::filesystem::create_directories(dir);
    ShapeSampleSettings ss;
    ss.near = 300;
    ss.volume = 100;
    ss.surface = 10;
    std::vector<ShapeSamples> shapes;
    shapes.push_back(sample_shape(mesh_sdf(Sphere(0.2), Eigen::Vector3d::Constant(-0.3), Eigen::Vector3d::Constant(0.3), 16), ss,
                                  "sphere", "test"));
    shapes.push_back(sample_shape(mesh_sdf(Box(Eigen::Vector3d(0.4, 0.3, 0.2)), Eigen::Vector3d::Constant(-0.3),
                                           Eigen::Vector3d::Constant(0.3), 16),
                                  ss, "box", "test"));
    DeepSdfFitSettings s;
    s.width = 10;
    s.depth = 3;
    s.code_dim = 4;
    s.first_omega = s.hidden_omega = 4;
    s.steps = 30;
    s.code_init_std = 0.3;
    DeepSdfFitter fit(shapes, s, "test");
    for (int k = 0; k < s.steps; ++k) fit.step();
    fit.family().save(dir / "family.h5");
    return dir / "family.h5";
  }();
  return path;
}

}  // namespace surfsup::sdf::test
