#include "sdf/marching_cubes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"

namespace surfsup::sdf {
namespace detail {
namespace {

Eigen::Vector3d corner_pos(int c) { return Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

// Corner of edge e = 4 * axis + m at its low end: the two free bits of m around bit `axis`.
int edge_base(int e) {
  const int axis = e / 4, m = e % 4;
  if (axis == 0) return m << 1;
  if (axis == 1) return (m & 1) | ((m >> 1) << 2);
  return m;
}

int edge_between(int a, int b) {
  if (a > b) std::swap(a, b);
  const int bit = a ^ b;
  const int axis = bit == 1 ? 0 : bit == 2 ? 1 : 2;
  for (int m = 0; m < 4; ++m)
    if (edge_base(4 * axis + m) == a) return 4 * axis + m;
  throw std::logic_error("marching cubes: corners are not adjacent");
}

struct CubeFaces {
  // faces[f] = 4 corners counter-clockwise seen from outside the cell; edges[f][i] joins
  // corners i and i + 1 (mod 4).
  std::array<std::array<int, 4>, 6> corners;
  std::array<std::array<int, 4>, 6> edges;
};

CubeFaces make_faces() {
  CubeFaces cf{};
  int f = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side, ++f) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n(axis) = side ? 1.0 : -1.0;
      Eigen::Vector3d u = Eigen::Vector3d::Unit((axis + 1) % 3), v = Eigen::Vector3d::Unit((axis + 2) % 3);
      if (!side) std::swap(u, v);  // so that u x v = n
      std::vector<int> cs;
      for (int c = 0; c < 8; ++c)
        if (((c >> axis) & 1) == side) cs.push_back(c);
      const Eigen::Vector3d centre = 0.25 * (corner_pos(cs[0]) + corner_pos(cs[1]) + corner_pos(cs[2]) + corner_pos(cs[3]));
      auto angle = [&](int c) {
        const Eigen::Vector3d d = corner_pos(c) - centre;
        return std::atan2(d.dot(v), d.dot(u));
      };
      std::sort(cs.begin(), cs.end(), [&](int a, int b) { return angle(a) < angle(b); });
      for (int i = 0; i < 4; ++i) {
        cf.corners[f][i] = cs[i];
        cf.edges[f][i] = edge_between(cs[i], cs[(i + 1) % 4]);
      }
    }
  }
  return cf;
}

// Minimum-total-diagonal-length triangulation of the directed loop `loop` (cell edge ids) that
// uses no diagonal joining two vertices on a common cell face (such a pair could be joined by the
// neighbouring cell as well, making a non-manifold edge). Triangles keep the loop's orientation.
void triangulate(const std::vector<int>& loop, const CubeFaces& cf, McCase& out) {
  const int n = static_cast<int>(loop.size());
  auto mid = [&](int e) -> Eigen::Vector3d { return 0.5 * (corner_pos(edge_base(e)) + corner_pos(edge_corner(e, 1))); };
  auto share_face = [&](int a, int b) {
    for (const auto& fe : cf.edges) {
      const bool ha = std::find(fe.begin(), fe.end(), a) != fe.end();
      const bool hb = std::find(fe.begin(), fe.end(), b) != fe.end();
      if (ha && hb) return true;
    }
    return false;
  };
  constexpr double kBad = 1e6;
  auto weight = [&](int i, int j) {  // i < j
    if (j == i + 1 || (i == 0 && j == n - 1)) return 0.0;
    const double len = (mid(loop[i]) - mid(loop[j])).norm();
    return share_face(loop[i], loop[j]) ? kBad + len : len;
  };
  std::vector<double> cost(static_cast<std::size_t>(n * n), 0.0);
  std::vector<int> split(static_cast<std::size_t>(n * n), -1);
  auto at = [n](int i, int j) { return static_cast<std::size_t>(i * n + j); };
  for (int len = 2; len < n; ++len) {
    for (int i = 0; i + len < n; ++i) {
      const int j = i + len;
      double best = 1e300;
      for (int k = i + 1; k < j; ++k) {
        const double c = cost[at(i, k)] + cost[at(k, j)] + weight(i, k) + weight(k, j);
        if (c < best - 1e-12) {
          best = c;
          split[at(i, j)] = k;
        }
      }
      cost[at(i, j)] = best;
    }
  }
  if (cost[at(0, n - 1)] >= kBad)
  {
    std::string s;
    for (int e : loop) s += std::to_string(e) + " ";
    throw std::logic_error("marching cubes: a loop has no triangulation without shared-face diagonals: " + s);
  }
  std::vector<std::pair<int, int>> stack{{0, n - 1}};
  while (!stack.empty()) {
    auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const int k = split[at(i, j)];
    if (out.num_triangles >= 16) throw std::logic_error("marching cubes: too many triangles in a case");
    auto& t = out.tri[out.num_triangles++];
    t[0] = loop[i];
    t[1] = loop[k];
    t[2] = loop[j];
    stack.push_back({i, k});
    stack.push_back({k, j});
  }
}

std::array<McCase, 256> build_table() {
  const CubeFaces cf = make_faces();
  std::array<McCase, 256> table{};
  for (int config = 0; config < 256; ++config) {
    auto inside = [config](int c) { return ((config >> c) & 1) != 0; };
    // next[e] = the edge where the segment starting at crossing edge e ends (-1: none yet).
    std::array<int, 12> next;
    next.fill(-1);
    for (int f = 0; f < 6; ++f) {
      const auto& cs = cf.corners[f];
      for (int i = 0; i < 4; ++i) {
        // A run of inside corners begins at corner i + 1 (edge i is an entry: out -> in).
        if (inside(cs[i]) || !inside(cs[(i + 1) % 4])) continue;
        int j = (i + 1) % 4;
        while (inside(cs[(j + 1) % 4])) j = (j + 1) % 4;
        const int entry = cf.edges[f][i], exit = cf.edges[f][j];
        if (next[entry] != -1) throw std::logic_error("marching cubes: edge starts two segments");
        next[entry] = exit;
      }
    }
    std::array<bool, 12> used{};
    for (int e0 = 0; e0 < 12; ++e0) {
      if (next[e0] == -1 || used[e0]) continue;
      std::vector<int> loop;
      for (int e = e0; !used[e]; e = next[e]) {
        if (next[e] == -1) throw std::logic_error("marching cubes: open segment chain");
        used[e] = true;
        loop.push_back(e);
      }
      triangulate(loop, cf, table[config]);
    }
  }
  return table;
}

}  // namespace

int edge_corner(int edge, int end) { return end == 0 ? edge_base(edge) : edge_base(edge) | (1 << (edge / 4)); }

const McCase& mc_case(int config) {
  static const std::array<McCase, 256> table = build_table();
  return table[static_cast<std::size_t>(config & 255)];
}

}  // namespace detail

namespace {

constexpr double kClampT = 1e-6;

}  // namespace

io::TriangleMesh marching_cubes(const ScalarGrid& g, double iso) {
  g.check("marching_cubes");
  if (!std::isfinite(iso)) fail("marching_cubes: iso value {} is not finite", iso);
  for (Eigen::Index n = 0; n < g.num_nodes(); ++n) {
    if (!std::isfinite(g.values(n))) {
      const Eigen::Index nx = g.dims.x(), ny = g.dims.y();
      fail("marching_cubes: grid value {} at node ({}, {}, {}) is not finite", g.values(n), n % nx, (n / nx) % ny,
           n / (nx * ny));
    }
  }
  const int nx = g.dims.x(), ny = g.dims.y(), nz = g.dims.z();
  const std::size_t layer = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  // Vertex ids of the grid edges near the current slab of cells (k .. k + 1): x- and y-edges of
  // node layers by parity, z-edges of the slab. -1 = not created yet.
  std::vector<int> xy_edges[2][2];
  for (auto& par : xy_edges)
    for (auto& ax : par) ax.assign(layer, -1);
  std::vector<int> z_edges(layer, -1);
  std::vector<double> verts;
  std::vector<int> faces;

  auto vertex = [&](int i, int j, int k, int axis) -> int {
    const std::size_t slot = static_cast<std::size_t>(i) + static_cast<std::size_t>(nx) * static_cast<std::size_t>(j);
    int& id = axis == 2 ? z_edges[slot] : xy_edges[k & 1][axis][slot];
    if (id >= 0) return id;
    const double va = g.at(i, j, k);
    const double vb = g.at(i + (axis == 0), j + (axis == 1), k + (axis == 2));
    const double t = std::clamp((iso - va) / (vb - va), kClampT, 1.0 - kClampT);
    Eigen::Vector3d p = g.node(i, j, k);
    p(axis) += t * g.spacing;
    id = static_cast<int>(verts.size() / 3);
    verts.insert(verts.end(), {p.x(), p.y(), p.z()});
    return id;
  };

  for (int k = 0; k + 1 < nz; ++k) {
    if (k > 0) {
      for (auto& ax : xy_edges[(k + 1) & 1]) std::fill(ax.begin(), ax.end(), -1);
      std::fill(z_edges.begin(), z_edges.end(), -1);
    }
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        int config = 0;
        for (int c = 0; c < 8; ++c)
          if (g.at(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)) < iso) config |= 1 << c;
        if (config == 0 || config == 255) continue;
        const detail::McCase& cs = detail::mc_case(config);
        for (int t = 0; t < cs.num_triangles; ++t) {
          for (int v = 0; v < 3; ++v) {
            const int e = cs.tri[t][v];
            const int c = detail::edge_corner(e, 0);
            faces.push_back(vertex(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1), e / 4));
          }
        }
      }
    }
  }
  io::TriangleMesh m;
  m.vertices = Eigen::Map<const io::RowMatrixX3d>(verts.data(), static_cast<Eigen::Index>(verts.size() / 3), 3);
  m.faces = Eigen::Map<const io::RowMatrixX3i>(faces.data(), static_cast<Eigen::Index>(faces.size() / 3), 3);
  return m;
}

io::TriangleMesh mesh_sdf(const Sdf& f, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution) {
  if (resolution < 1) fail("mesh_sdf: resolution {} must be at least 1", resolution);
  const double longest = (hi - lo).maxCoeff();
  if (!(longest > 0.0) || !std::isfinite(longest)) fail("mesh_sdf: the box [lo, hi] is empty or not finite");
  const double h = longest / resolution;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(h);
  ScalarGrid g = grid_layout(lo - margin, hi + margin, h);
  sample_values(f, g);
  const int nx = g.dims.x(), ny = g.dims.y(), nz = g.dims.z();
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) {
          double& v = g.values(g.index(i, j, k));
          v = std::max(v, 0.0);  // NaN stays NaN and is reported by marching_cubes
        }
  return marching_cubes(g, 0.0);
}

}  // namespace surfsup::sdf
