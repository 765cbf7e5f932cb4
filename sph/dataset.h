#pragma once
// Dataset generation (`surfsup generate problems/datasets/<recipe>.toml`): scenes drawn from a
// seeded recipe — a block of water above one random surface (a primitive, a pairwise union, a
// funnel) placed and rotated at random in the container — simulated with DFSPH and written as
// trajectories <output>/<split>/<index>.h5 (sph/trajectory.h).
//
// Recipe (every key listed; unknown keys are errors):
//   [dataset]
//   name = "primshapes"
//   output = "data/primshapes"            # relative to the current folder
//   seed = 1
//   frames = 200                          # frames after the initial one (dt = 5 ms)
//   particle_radius = 0.025
//   splits = { train = 200, valid = 20, test = 20 }
//   container = { min = [0, 0, 0], max = [1, 1, 2] }
//   [fluid]
//   size_min = [0.2, 0.2, 0.2]            # block edge lengths, uniform per axis
//   size_max = [0.4, 0.4, 0.4]
//   bottom = [1.0, 1.3]                   # height of the block's bottom face, or instead
//   # height_above = [0.1, 0.9]           #   its height above the top of the surface's bounds
//   offset = 0.1                          # horizontal offset of its centre from the surface's
//   velocity_min = [-1, -1, -2]           # optional: initial velocity per axis (m/s), uniform;
//   velocity_max = [1, 1, 0]              #   both or neither (default: at rest)
//   blocks = [1, 3]                       # optional: number of blocks, uniform (default [1, 1]);
//                                         #   further blocks do not overlap earlier ones (a block
//                                         #   with no free place in 20 draws is left out)
//   [fluid.test]                          # optional per split (train, valid, test): any [fluid]
//   bottom = [1.0, 1.3]                   #   key, overriding it for that split's scenes
// A recipe without the optional keys draws the same scenes as before they existed.
//   [surface]
//   kind = "primitive"                    # primitive | union | funnel
//   types = ["sphere", "box", "cylinder", "cone", "torus"]
//   position_min = [0.35, 0.35, 0.2]      # surface centre, uniform per axis
//   position_max = [0.65, 0.65, 0.5]
//   rotate = true                         # uniformly random orientation
//   [surface.ranges]                      # per type: each TOML key of the shape -> [lo, hi]
//   sphere = { radius = [0.1, 0.25] }     # (vector keys such as box size: each component)
// or, for given objects (real meshes as neural SDFs, any surface file):
//   kind = "files"
//   files = ["problems/surfaces/complex/bunny.toml", ...]  # surface TOML files; scene i takes
//                                         #   file i mod n
//   position_min, position_max            # as above
//   rotate = true                         # about z only: objects stay upright
//   on_floor = true                       # the lowest point of the object's bounds on the floor
//
// Scene i of split s uses its own random stream (seed, split, i), so any subset can be
// (re)generated alone and the result does not depend on the order or on the number of workers.
// Resume: scenes whose file exists are skipped (files are written atomically). Two scenes run at
// a time (one per core), each solver single-threaded. At the end <output>/index.json lists every
// scene and holds per-dimension mean and std of the training fluid particles' velocities and
// accelerations (frame differences, m/frame and m/frame^2) for the normaliser, and per split the
// statistics of the scenes ("statistics": particles per scene, initial and overall speeds in m/s,
// and the share of particle-frames within one kernel support 4r of a solid, surface or walls,
// over every 10th frame).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sph/scene.h"

namespace surfsup::sph {

struct DatasetRecipe;  // parsed recipe (dataset.cpp)

struct GenerateOptions {
  int workers = 2;          // scenes simulated at once
  int only_first = -1;      // per split, generate only the first N scenes (-1: all)
};

struct GenerateSummary {
  int generated = 0, skipped = 0, failed = 0;
  double seconds = 0.0;
  std::filesystem::path index;
};

// Draws scene `index` of `split` from the recipe file (for tests and inspection).
Scene draw_scene(const std::filesystem::path& recipe, const std::string& split, int index);
GenerateSummary generate_dataset(const std::filesystem::path& recipe, const GenerateOptions& options);

}  // namespace surfsup::sph
