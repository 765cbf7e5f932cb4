#pragma once
// Shaded pictures of an SDF by sphere tracing: the surface lit by a key light with soft shadows
// and ambient occlusion, over a checkered ground plane at the bottom of the framed box.
// Sphere tracing steps by F, which is safe for exact SDFs and for bounds (|F| <= distance).
#include <Eigen/Core>

#include "io/png.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

struct RenderOptions {
  int width = 800;
  int height = 600;
  // Direction from the framed box's centre towards the camera (need not be unit).
  Eigen::Vector3d view_dir{1.0, -1.35, 1.1};
  double fov_deg = 32.0;
  // Region to frame; if unbounded, the surface's bounds() are used (Error if those are unbounded).
  Aabb frame;
  bool ground = true;   // checkered plane at frame.lo.z
  bool shadows = true;  // soft shadows and ambient occlusion
  io::Rgb surface_color{205, 140, 75};
  // Optional particles drawn as spheres of `particle_radius` (fluid): N x 3, may be null; must
  // outlive the call.
  const Points* particles = nullptr;
  double particle_radius = 0.02;
  io::Rgb particle_color{60, 120, 215};
};

// Renders `sdf` (and the particles, if any; thread-parallel over rows). Throws Error if nothing
// bounded can be framed.
io::Image render(const Sdf& sdf, const RenderOptions& options = {});

}  // namespace surfsup::sdf
