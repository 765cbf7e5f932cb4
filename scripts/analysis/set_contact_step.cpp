// Copies a model checkpoint with another contact step (model/gnn.h, GnnConfig::contact_step) and,
// for the passive step, optionally another restitution (GnnConfig::contact_restitution): the same weights, normalisation and config otherwise; no training state. This is how
// results/models/experiments/surfsup-v2-head-29000-passive.ema.h5 was made from
// surfsup-v2-head-29000.ema.h5 (results/models/README.md, "Passive contacts"). Build (after
// scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/set_contact_step.cpp -o /tmp/set_contact_step build/model/libsurfsup_model.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lz -ltomlplusplus
//   /tmp/set_contact_step IN.h5 OUT.h5 passive [RESTITUTION]       (or free, inelastic)
#include <cstdio>
#include <exception>
#include <string>

#include "model/checkpoint.h"

int main(int argc, char** argv) {
  using namespace surfsup::model;
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr, "usage: %s IN.h5 OUT.h5 free|inelastic|passive [RESTITUTION]\n", argv[0]);
    return 2;
  }
  try {
    const Checkpoint in = load_checkpoint(argv[1]);
    ModelConfig config = in.model.config();
    config.gnn.contact_step = parse_contact_step(argv[3]);
    config.gnn.contact_restitution = argc == 5 ? std::stod(argv[4]) : 1.0;
    Model<float> out(config);
    out.params() = in.model.params();
    save_checkpoint(argv[2], out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
