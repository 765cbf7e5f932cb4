#include "sdf/mesh_chamfer.h"

#include "core/error.h"
#include "sdf/mesh_distance.h"
#include "sdf/signed_samples.h"
#include "sdf/surface_sampling.h"

namespace surfsup::sdf {

MeshChamfer mesh_chamfer(const io::TriangleMesh& a, const io::TriangleMesh& b, int n, std::uint64_t seed) {
  if (n < 1) fail("mesh_chamfer: n = {} must be positive", n);
  const MeshDistance da(a, false), db(b, false);
  const Points pa = sample_surface(a, n, mix_seed(seed, 1)), pb = sample_surface(b, n, mix_seed(seed, 2));
  Eigen::VectorXd d;
  MeshChamfer c;
  db.signed_distances(pa, d);  // unsigned for an open mesh; abs() for a closed one
  c.a_to_b = d.cwiseAbs().mean();
  da.signed_distances(pb, d);
  c.b_to_a = d.cwiseAbs().mean();
  return c;
}

}  // namespace surfsup::sdf
